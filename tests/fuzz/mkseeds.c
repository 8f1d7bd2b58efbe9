/*
 * mkseeds.c: writes the message seeds of the fuzz corpus
 * (tests/fuzz/corpus/msg/): one well-formed message of each kind, made
 * by the pack functions of common/msg.c, behind the selector byte that
 * fuzz_msg.c reads.  Run by 'make fuzz-seeds'; the output is committed.
 *
 *   mkseeds DIR
 */
#include <stdio.h>
#include <string.h>

#include "msg.h"
#include "vp.h"

static void put(const char *dir, const char *name, int sel, const msg_buf *b)
{
    char path[1200];
    FILE *f;
    unsigned char s = (unsigned char)sel;

    snprintf(path, sizeof path, "%s/%s", dir, name);
    f = fopen(path, "wb");
    if (f == NULL) {
        perror(path);
        return;
    }
    fwrite(&s, 1, 1, f);
    fwrite(b->p, 1, b->len, f);
    fclose(f);
}

int main(int argc, char **argv)
{
    const char *dir = argc > 1 ? argv[1] : ".";
    msg_buf b;
    msg_init in;
    msg_volume vol;
    msg_frame fr;
    vp_params p;
    msg_piece pc;
    msg_image im;
    msg_error e;
    float px[4 * 4 * 4];
    unsigned char data[64];
    int i;

    msg_buf_init(&b);
    memset(&in, 0, sizeof in);
    in.size = 3;
    in.rank = 1;
    for (i = 0; i < 3; i++)
        in.tids[i] = 0x40001 + i;
    msg_pack_init(&b, &in);
    put(dir, "init", 0, &b);
    msg_pack_bell(&b, 40000, "127.0.0.1");
    put(dir, "bell", 1, &b);
    memset(&vol, 0, sizeof vol);
    snprintf(vol.vf.path, sizeof vol.vf.path, "/data/vol.nrrd");
    snprintf(vol.vf.datapath, sizeof vol.vf.datapath, "/data/vol.nrrd");
    vol.vf.format = VP_FMT_NRRD;
    vol.vf.type = VP_TYPE_UINT8;
    for (i = 0; i < 3; i++)
        vol.vf.dim[i] = 16;
    vp_volfile_geom_default(&vol.vf);
    vol.nbricks = 2;
    vol.ghost = 1;
    for (i = 0; i < 3; i++) {
        vol.lo[0][i] = vol.lo[1][i] = 0;
        vol.hi[0][i] = vol.hi[1][i] = 16;
    }
    vol.hi[0][0] = 8;
    vol.lo[1][0] = 8;
    msg_pack_volume(&b, &vol);
    put(dir, "volume", 2, &b);
    vp_params_default(&p);
    memset(&fr, 0, sizeof fr);
    fr.frame = 1;
    fr.what = MSG_FR_VIEW | MSG_FR_TF;
    msg_pack_frame(&b, &fr, &p);
    put(dir, "frame", 3, &b);
    msg_pack_quit(&b);
    put(dir, "quit", 4, &b);
    memset(&pc, 0, sizeof pc);
    memset(data, 7, sizeof data);
    pc.frame = 1;
    pc.x1 = 2;
    pc.y1 = 2;
    pc.raw_len = pc.data_len = sizeof data;
    msg_pack_piece(&b, &pc, data, sizeof data, sizeof data);
    put(dir, "piece", 5, &b);
    memset(&im, 0, sizeof im);
    memset(px, 0, sizeof px);
    im.frame = 1;
    im.width = im.height = 4;
    im.imbalance = 1;
    im.npes = 1;
    msg_pack_image(&b, &im, px);
    put(dir, "image", 6, &b);
    memset(&e, 0, sizeof e);
    e.pe = 2;
    e.code = 1;
    snprintf(e.text, sizeof e.text, "cannot open volume");
    msg_pack_error(&b, &e);
    put(dir, "error", 7, &b);
    msg_buf_free(&b);
    return 0;
}
