/*
 * bell.c: the socket doorbell of PE 0.  The master connects over TCP and
 * sends the per-run cookie it gave PE 0 in the INIT message (over PVM),
 * then writes one byte before each PVM message it sends to PE 0.  PE 0
 * sleeps in poll() on the connection, so it uses no CPU while the master
 * is idle; a byte may arrive before its PVM message, so PE 0 then calls
 * a blocking pvm_recv (PVM.md section 4.3).  EOF means the master died.
 */
#include <errno.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <stdio.h>
#include <string.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include "slave.h"

int bell_listen(int *fd, int *port, int any_interface, char *err,
                size_t errlen)
{
    struct sockaddr_in a;
    socklen_t alen = sizeof a;
    int s = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);

    if (s < 0) {
        snprintf(err, errlen, "doorbell: socket: %s", strerror(errno));
        return -1;
    }
    memset(&a, 0, sizeof a);
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(any_interface ? INADDR_ANY : INADDR_LOOPBACK);
    a.sin_port = 0;
    if (bind(s, (struct sockaddr *)&a, sizeof a) < 0 || listen(s, 4) < 0
        || getsockname(s, (struct sockaddr *)&a, &alen) < 0) {
        snprintf(err, errlen, "doorbell: bind/listen: %s", strerror(errno));
        close(s);
        return -1;
    }
    *fd = s;
    *port = ntohs(a.sin_port);
    return 0;
}

static double mono_ms(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec * 1e3 + t.tv_nsec / 1e6;
}

/* Read exactly n bytes before the deadline; 0 or -1. */
static int read_full(int fd, unsigned char *p, size_t n, double deadline)
{
    size_t got = 0;
    while (got < n) {
        struct pollfd pf = { fd, POLLIN, 0 };
        int left = (int)(deadline - mono_ms()), r;
        ssize_t k;
        if (left <= 0)
            return -1;
        r = poll(&pf, 1, left);
        if (r < 0 && errno == EINTR)
            continue;
        if (r <= 0)
            return -1;
        k = read(fd, p + got, n - got);
        if (k <= 0)
            return -1;
        got += (size_t)k;
    }
    return 0;
}

int bell_accept(int lfd, const unsigned char *cookie, int timeout_ms,
                char *err, size_t errlen)
{
    double deadline = mono_ms() + timeout_ms;
    int bad = 0;

    for (;;) {
        struct pollfd pf = { lfd, POLLIN, 0 };
        unsigned char got[MSG_COOKIE_LEN];
        int left = (int)(deadline - mono_ms()), r, fd, one = 1;

        if (left <= 0) {
            snprintf(err, errlen, "doorbell: the master did not connect "
                     "within %d ms (%d connections with a wrong cookie "
                     "dropped)", timeout_ms, bad);
            return -1;
        }
        r = poll(&pf, 1, left);
        if (r < 0 && errno == EINTR)
            continue;
        if (r <= 0)
            continue;
        fd = accept4(lfd, NULL, NULL, SOCK_CLOEXEC);
        if (fd < 0)
            continue;
        if (read_full(fd, got, sizeof got, mono_ms() + 5000) == 0
            && memcmp(got, cookie, sizeof got) == 0) {
            setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
            return fd;
        }
        bad++;
        close(fd);
    }
}

int bell_wait(int fd)
{
    unsigned char buf[256];
    struct pollfd pf = { fd, POLLIN, 0 };

    for (;;) {
        int r = poll(&pf, 1, -1);
        ssize_t k;
        if (r < 0 && errno == EINTR)
            continue;
        if (r < 0)
            return -1;
        k = read(fd, buf, sizeof buf);
        if (k < 0 && errno == EINTR)
            continue;
        if (k < 0)
            return errno == ECONNRESET ? 0 : -1;
        return (int)k;
    }
}
