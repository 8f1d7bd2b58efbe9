/*
 * pvmrun.c: the master's side of the virtual machine.  Joins (or starts)
 * a pvmd, spawns the slaves by absolute path, asks for an exit
 * notification of each, sends INIT, connects the doorbell of PE 0, and
 * then for every message to PE 0 sends it over PVM and rings the bell.
 * Any PE that exits, reports an error, or a frame that takes too long
 * ends the run with one message naming the PE; the remaining slaves are
 * killed and a pvmd the master started is halted, so nothing is left.
 */
#include <arpa/inet.h>
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include "master.h"

static double real_s(void)
{
    struct timespec t;
    clock_gettime(CLOCK_REALTIME, &t);
    return (double)t.tv_sec + t.tv_nsec / 1e9;
}

/* The slave executable: --slave, else 'slave' next to /proc/self/exe. */
static void slave_path(const master *m, char *out, size_t len)
{
    char exe[PATH_MAX];
    ssize_t n;
    char *slash;

    if (m->o.slave) {
        snprintf(out, len, "%s", m->o.slave);
        return;
    }
    n = readlink("/proc/self/exe", exe, sizeof exe - 1);
    if (n <= 0) {
        snprintf(out, len, "slave");
        return;
    }
    exe[n] = '\0';
    slash = strrchr(exe, '/');
    if (slash)
        *slash = '\0';
    snprintf(out, len, "%s/slave", exe);
}

static void get_cookie(master *m, unsigned char *cookie)
{
    int fd = open("/dev/urandom", O_RDONLY | O_CLOEXEC);
    ssize_t n = fd >= 0 ? read(fd, cookie, MSG_COOKIE_LEN) : -1;

    if (fd >= 0)
        close(fd);
    if (n != MSG_COOKIE_LEN)
        master_die(m, "cannot read a doorbell cookie from '/dev/urandom': "
                   "%s", strerror(errno));
}

/* Receive from PE 0 or any PE; a death or error report ends the run. */
static void recv_or_die(master *m, int src, int tag, int timeout_ms,
                        const char *during, void **buf, size_t *len,
                        int *got_tag)
{
    int rc, from = COMM_ANY;

    for (;;) {
        rc = comm_recv_timed(m->c, src, COMM_ANY, timeout_ms, buf, len,
                             &from, got_tag);
        if (rc == COMM_ERR_PEER_DIED) {
            int dead = commpvm_dead_tid(m->c), pe = from;
            if (pe >= 0 && pe < m->c->size)
                m->alive[pe] = 0;
            master_die(m, "pe %d (t%x) exited during %s", pe, dead, during);
        }
        if (rc == COMM_ERR_TIMEOUT)
            master_die(m, "no answer from the slaves within %d s during %s "
                       "(see --timeout)", timeout_ms / 1000, during);
        if (rc)
            master_die(m, "during %s: %s", during, m->c->err);
        if (*got_tag == MSG_TAG_ERROR) {
            msg_error e;
            char err[256];
            if (msg_unpack_error(&e, *buf, *len, err, sizeof err))
                master_die(m, "pe %d: bad error report: %s", from, err);
            master_die(m, "pe %d: %s", e.pe, e.text);
        }
        if (tag == COMM_ANY || *got_tag == tag)
            return;
        master_die(m, "unexpected '%s' message from pe %d during %s",
                   msg_tag_name(*got_tag), from, during);
    }
}

static void connect_bell(master *m, const char *host, int port,
                         const unsigned char *cookie)
{
    struct addrinfo hints, *ai = NULL, *p;
    char ports[16];
    int fd = -1, one = 1, rc;

    memset(&hints, 0, sizeof hints);
    hints.ai_family = AF_INET;
    hints.ai_socktype = SOCK_STREAM;
    snprintf(ports, sizeof ports, "%d", port);
    rc = getaddrinfo(host, ports, &hints, &ai);
    if (rc != 0)
        master_die(m, "doorbell: cannot resolve pe 0's host '%s': %s", host,
                   gai_strerror(rc));
    for (p = ai; p && fd < 0; p = p->ai_next) {
        fd = socket(p->ai_family, p->ai_socktype | SOCK_CLOEXEC,
                    p->ai_protocol);
        if (fd >= 0 && connect(fd, p->ai_addr, p->ai_addrlen) < 0) {
            close(fd);
            fd = -1;
        }
    }
    freeaddrinfo(ai);
    if (fd < 0)
        master_die(m, "doorbell: cannot connect to pe 0 at %s:%d: %s", host,
                   port, strerror(errno));
    setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    if (write(fd, cookie, MSG_COOKIE_LEN) != MSG_COOKIE_LEN)
        master_die(m, "doorbell: cannot send the cookie: %s",
                   strerror(errno));
    m->bell = fd;
}

void pvmrun_check(master *m)
{
    char prog[PATH_MAX + 16];

    slave_path(m, prog, sizeof prog);
    if (prog[0] != '/')
        master_die(m, "bad value for '--slave': '%s' (expected an absolute "
                   "path; pvmd does not search $PATH)", prog);
    if (access(prog, X_OK) != 0)
        master_die(m, "cannot find the slave executable '%s': %s (install "
                   "it next to master or give --slave PATH)", prog,
                   strerror(errno));
}

void pvmrun_start(master *m)
{
    commpvm_self self;
    char err[2400], prog[PATH_MAX + 16];
    msg_init in;
    void *buf;
    size_t len;
    int i, got, tag, port;
    char host[256];
    unsigned char cookie[MSG_COOKIE_LEN];

    slave_path(m, prog, sizeof prog);
    pvmrun_check(m);
    signal(SIGPIPE, SIG_IGN);
    if (commpvm_enroll(&self, 1, err, sizeof err))
        master_die(m, "%s", err);
    m->mytid = self.tid;
    m->started_pvmd = self.started_pvmd;
    if (self.is_slave)
        master_die(m, "started by another PVM task (parent t%x); the "
                   "master must be started from a shell or the pvm "
                   "console", self.parent);
    commpvm_catchout(stderr);
    if (commpvm_route_set(!m->o.no_direct, m->o.frag_size, err,
                          sizeof err))
        master_die(m, "%s", err);
    got = commpvm_spawn(prog, NULL, m->o.npes, m->tids, err, sizeof err);
    for (i = 0; i < m->o.npes; i++)
        m->alive[i] = got > 0 && i < m->o.npes && m->tids[i] > 0;
    m->started = 1;
    if (got != m->o.npes)
        master_die(m, "%s", err);
    commpvm_notify_exit(m->tids, m->o.npes, MSG_TAG_EXIT);
    m->c = commpvm_comm_new(COMM_MASTER, m->o.npes, m->tids, m->mytid,
                            MSG_TAG_EXIT);
    if (m->c == NULL)
        master_die(m, "out of memory");
    get_cookie(m, cookie);
    memset(&in, 0, sizeof in);
    in.size = m->o.npes;
    in.master_tid = m->mytid;
    memcpy(in.tids, m->tids, sizeof in.tids);
    in.flags = (m->o.no_zlib ? 0 : MSG_F_ZLIB)
        | (m->o.no_direct ? 0 : MSG_F_DIRECT) | (m->o.stats ? MSG_F_STATS
                                                  : 0);
    in.frag_size = m->o.frag_size;
    in.delay_ms = m->o.delay_ms;
    for (i = 0; i < m->o.npes; i++) {
        in.rank = i;
        /* only PE 0 needs the doorbell cookie */
        if (i == 0)
            memcpy(in.cookie, cookie, sizeof cookie);
        else
            memset(in.cookie, 0, sizeof in.cookie);
        if (msg_pack_init(&m->sb, &in)
            || comm_send(m->c, i, MSG_TAG_INIT, m->sb.p, m->sb.len))
            master_die(m, "cannot send init to pe %d: %s", i, m->c->err);
    }
    recv_or_die(m, 0, MSG_TAG_BELL, 60000, "startup", &buf, &len, &tag);
    if (msg_unpack_bell(&port, host, sizeof host, buf, len, err,
                        sizeof err))
        master_die(m, "pe 0: %s", err);
    connect_bell(m, host, port, cookie);
    memset(cookie, 0, sizeof cookie);
    if (m->o.verbose)
        for (i = 0; i < m->o.npes; i++)
            fprintf(stderr, "master: pe %d tid t%x pid %d\n", i, m->tids[i],
                    commpvm_pid_of(m->tids[i]));
    if (m->o.verbose)
        fprintf(stderr, "master: tid t%x pid %d%s, doorbell port %d\n",
                m->mytid, (int)getpid(),
                m->started_pvmd ? ", started a private pvmd" : "", port);
}

/* Send a message to PE 0 and ring the doorbell. */
static void send_pe0(master *m, int tag, const char *what)
{
    unsigned char ding = 1;

    if (m->sb.err)
        master_die(m, "out of memory packing a %s message", what);
    if (comm_send(m->c, 0, tag, m->sb.p, m->sb.len))
        master_die(m, "cannot send the %s message to pe 0: %s", what,
                   m->c->err);
    if (write(m->bell, &ding, 1) != 1)
        master_die(m, "pe 0 (t%x) closed the doorbell before the %s "
                   "message (%s)", m->tids[0], what, strerror(errno));
}

void pvmrun_volume(master *m)
{
    msg_pack_volume(&m->sb, m->vol);
    send_pe0(m, MSG_TAG_VOLUME, "volume");
}

void pvmrun_frame(master *m, const scene *s, unsigned what, msg_image *img)
{
    msg_frame f;
    char err[256], during[64];
    void *buf;
    size_t len;
    int tag;

    f.frame = ++m->frame;
    f.what = what;
    f.t_sent = real_s();
    msg_pack_frame(&m->sb, &f, &s->p);
    send_pe0(m, MSG_TAG_FRAME, "frame");
    if (m->t_start == 0)
        m->t_start = master_now_ms();
    snprintf(during, sizeof during, "frame %d", f.frame);
    recv_or_die(m, COMM_ANY, MSG_TAG_IMAGE, m->o.timeout_s * 1000, during,
                &buf, &len, &tag);
    if (msg_unpack_image(img, buf, len, err, sizeof err))
        master_die(m, "pe 0: %s", err);
    if (img->frame != f.frame || img->width != s->p.width
        || img->height != s->p.height)
        master_die(m, "pe 0 sent frame %d (%dx%d) for frame %d (%dx%d)",
                   img->frame, img->width, img->height, f.frame,
                   s->p.width, s->p.height);
    if (!(img->imbalance >= 1))     /* not measured by the PEs */
        img->imbalance = m->imbalance;
}

/* Wait until every slave still alive has exited (or the deadline). */
static int wait_exits(master *m, int timeout_ms)
{
    double deadline = master_now_ms() + timeout_ms;
    int left = 0, i;

    for (i = 0; i < m->o.npes; i++)
        left += m->alive[i];
    while (left > 0) {
        void *buf;
        size_t len;
        int from, tag, rc;
        int ms = (int)(deadline - master_now_ms());
        if (ms <= 0)
            break;
        rc = comm_recv_timed(m->c, COMM_ANY, MSG_TAG_EXIT, ms, &buf, &len,
                             &from, &tag);
        if (rc == COMM_ERR_PEER_DIED) {
            if (from >= 0 && from < m->o.npes && m->alive[from]) {
                m->alive[from] = 0;
                left--;
            }
        } else if (rc) {
            break;
        }
    }
    return left;
}

static void leave_vm(master *m)
{
    if (m->bell >= 0)
        close(m->bell);
    m->bell = -1;
    if (m->started_pvmd)
        commpvm_halt();
    else
        commpvm_exit();
    commpvm_comm_free(m->c);
    m->c = NULL;
    m->started = 0;
}

void pvmrun_quit(master *m)
{
    int i;

    msg_pack_quit(&m->sb);
    send_pe0(m, MSG_TAG_QUIT, "quit");
    if (wait_exits(m, 10000) > 0) {
        fprintf(stderr, "master: warning: slaves still running 10 s after "
                "quit; killing them\n");
        for (i = 0; i < m->o.npes; i++)
            if (m->alive[i])
                commpvm_kill(m->tids[i]);
        wait_exits(m, 3000);
    }
    leave_vm(m);
}

void pvmrun_abort(master *m)
{
    int i;

    m->started = 0;     /* master_die must not recurse into here */
    if (m->bell >= 0)
        close(m->bell);
    m->bell = -1;
    for (i = 0; i < m->o.npes; i++)
        if (m->alive[i] && m->tids[i] > 0)
            commpvm_kill(m->tids[i]);
    if (m->c)
        wait_exits(m, 3000);
    leave_vm(m);
}
