/*
 * fuzz_msg.c: every message unpack of common/msg.c (what the master and
 * the slaves receive from the network) on arbitrary bytes: the first
 * byte picks the message, the rest is the message.  Each unpack must
 * accept or refuse with a message, and what it accepts must be in the
 * ranges the receivers rely on.
 */
#include <stdlib.h>
#include <string.h>

#include "fuzz.h"
#include "msg.h"

static void must_say(int rc, const char *err)
{
    if (rc != 0 && err[0] == '\0')
        abort();
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static msg_init in;
    static msg_volume vol;
    static msg_frame fr;
    static vp_params p;
    static msg_piece pc;
    static msg_image im;
    static msg_error e;
    char err[512] = "", host[256];
    const uint8_t *b;
    size_t n;
    int rc, port;

    if (size < 1)
        return 0;
    b = data + 1;
    n = size - 1;
    switch (data[0] % 8) {
    case 0:
        rc = msg_unpack_init(&in, b, n, err, sizeof err);
        if (rc == 0 && (in.size < 1 || in.size > MSG_MAX_PES || in.rank < 0
                        || in.rank >= in.size))
            abort();
        break;
    case 1:
        rc = msg_unpack_bell(&port, host, sizeof host, b, n, err,
                             sizeof err);
        if (rc == 0 && (port < 1 || port > 65535 || !memchr(host, 0,
                                                            sizeof host)))
            abort();
        break;
    case 2:
        rc = msg_unpack_volume(&vol, b, n, err, sizeof err);
        if (rc == 0 && (vol.nbricks < 1 || vol.nbricks > MSG_MAX_PES))
            abort();
        break;
    case 3:
        vp_params_default(&p);
        rc = msg_unpack_frame(&fr, &p, b, n, err, sizeof err);
        break;
    case 4:
        rc = msg_unpack_quit(b, n, err, sizeof err);
        break;
    case 5:
        rc = msg_unpack_piece(&pc, b, n, err, sizeof err);
        if (rc == 0 && (pc.x1 < pc.x0 || pc.y1 < pc.y0
                        || pc.data + pc.data_len > b + n))
            abort();
        break;
    case 6:
        rc = msg_unpack_image(&im, b, n, err, sizeof err);
        if (rc == 0 && (im.width < 1 || im.height < 1
                        || (const uint8_t *)(im.rgba + (size_t)im.width
                                             * (size_t)im.height * 4)
                               > b + n))
            abort();
        break;
    default:
        rc = msg_unpack_error(&e, b, n, err, sizeof err);
        if (rc == 0 && !memchr(e.text, 0, sizeof e.text))
            abort();
        break;
    }
    must_say(rc, err);
    return 0;
}
