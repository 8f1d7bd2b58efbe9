/*
 * bell.c: the socket doorbell of PE 0.  The master connects over TCP and
 * sends the per-run cookie it gave PE 0 in the INIT message (over PVM),
 * then writes one byte before each PVM message it sends to PE 0.  Every
 * connection is served at once (poll over all of them) and one that has
 * not sent the whole cookie within BELL_COOKIE_MS, or sends a wrong one,
 * is dropped, so no number of silent or wrong connections from other
 * local processes delays the master's.  PE 0
 * sleeps in poll() on the connection, so it uses no CPU while the master
 * is idle; a byte may arrive before its PVM message, so PE 0 then calls
 * a blocking pvm_recv (common/pvm-notes.md §4.3).  EOF means the master died.
 */
#include <errno.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <stdio.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

#include "clock.h"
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
    if (bind(s, (struct sockaddr *)&a, sizeof a) < 0 || listen(s, SOMAXCONN) < 0
        || getsockname(s, (struct sockaddr *)&a, &alen) < 0) {
        snprintf(err, errlen, "doorbell: bind/listen: %s", strerror(errno));
        close(s);
        return -1;
    }
    *fd = s;
    *port = ntohs(a.sin_port);
    return 0;
}

/* A connection that has not yet sent a whole cookie. */
typedef struct bell_pending {
    int fd;
    size_t got;                         /* cookie bytes so far */
    unsigned char buf[MSG_COOKIE_LEN];
    double deadline;                    /* ms, clk_mono_ms() clock */
} bell_pending;

static void drop(bell_pending *p, int *n, int i, int *bad)
{
    close(p[i].fd);
    p[i] = p[--*n];
    (*bad)++;
}

int bell_accept(int lfd, const unsigned char *cookie, int timeout_ms,
                char *err, size_t errlen)
{
    static bell_pending p[BELL_PENDING_MAX];
    struct pollfd pf[BELL_PENDING_MAX + 1];
    double deadline = clk_mono_ms() + timeout_ms;
    int n = 0, bad = 0, i, fl;

    /* every connection is served at once: none waits for another */
    fl = fcntl(lfd, F_GETFL);
    if (fl >= 0)
        fcntl(lfd, F_SETFL, fl | O_NONBLOCK);
    for (;;) {
        double now = clk_mono_ms(), wake = deadline;
        int r, left;

        for (i = 0; i < n;) {
            if (p[i].deadline <= now) {
                drop(p, &n, i, &bad);       /* silent too long */
                continue;
            }
            if (p[i].deadline < wake)
                wake = p[i].deadline;
            i++;
        }
        if (now >= deadline) {
            while (n > 0)
                drop(p, &n, 0, &bad);
            snprintf(err, errlen, "doorbell: the master did not connect "
                     "within %d ms (%d connections without the cookie "
                     "dropped)", timeout_ms, bad);
            return -1;
        }
        pf[0].fd = lfd;
        pf[0].events = POLLIN;
        pf[0].revents = 0;
        for (i = 0; i < n; i++) {
            pf[i + 1].fd = p[i].fd;
            pf[i + 1].events = POLLIN;
            pf[i + 1].revents = 0;
        }
        left = (int)(wake - now) + 1;
        r = poll(pf, (nfds_t)n + 1, left);
        if (r < 0 && errno != EINTR) {
            snprintf(err, errlen, "doorbell: poll: %s", strerror(errno));
            return -1;
        }
        if (r <= 0)
            continue;
        /* the pending ones first: indexes in pf match p only until a
         * drop or an accept changes p */
        for (i = n - 1; i >= 0; i--) {
            ssize_t k;
            if (!(pf[i + 1].revents & (POLLIN | POLLHUP | POLLERR)))
                continue;
            k = read(p[i].fd, p[i].buf + p[i].got,
                     sizeof p[i].buf - p[i].got);
            if (k < 0 && (errno == EAGAIN || errno == EINTR))
                continue;
            if (k <= 0) {
                drop(p, &n, i, &bad);
                continue;
            }
            p[i].got += (size_t)k;
            if (p[i].got < sizeof p[i].buf)
                continue;
            if (memcmp(p[i].buf, cookie, MSG_COOKIE_LEN) == 0) {
                int fd = p[i].fd, one = 1, j;
                for (j = 0; j < n; j++)
                    if (j != i)
                        close(p[j].fd);
                fl = fcntl(fd, F_GETFL);
                if (fl >= 0)
                    fcntl(fd, F_SETFL, fl & ~O_NONBLOCK);
                setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
                return fd;
            }
            drop(p, &n, i, &bad);           /* wrong cookie */
        }
        if (pf[0].revents & POLLIN) {
            for (;;) {
                int fd = accept4(lfd, NULL, NULL,
                                 SOCK_CLOEXEC | SOCK_NONBLOCK);
                if (fd < 0)
                    break;
                if (n == BELL_PENDING_MAX)
                    drop(p, &n, 0, &bad);   /* a flood: oldest goes */
                p[n].fd = fd;
                p[n].got = 0;
                p[n].deadline = clk_mono_ms() + BELL_COOKIE_MS;
                n++;
            }
        }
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
