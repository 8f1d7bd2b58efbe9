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

#include "comm_pvm.h"
#include "master.h"

/* The slave executable: --slave; else, from the master's own directory
 * (/proc/self/exe, so a link to the master in PVM's ep path changes
 * nothing), the installed layout's ../libexec/pvr/pvr-slave (make
 * install: PREFIX/bin/pvr-master beside PREFIX/libexec/pvr/pvr-slave,
 * relative, so a DESTDIR or moved install works) when it exists, else
 * the build tree's 'slave' beside it (bin/master).  The private path
 * comes first: an installed master must never pick up some other
 * package's PREFIX/bin/slave. */
#define SLAVE_INSTALLED "../libexec/pvr/pvr-slave"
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
    snprintf(out, len, "%s/" SLAVE_INSTALLED, exe);
    if (access(out, X_OK) == 0)
        return;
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
    if (m->o.verbose) {
        struct sockaddr_in peer, me;
        socklen_t pl = sizeof peer, ml = sizeof me;
        char ps[INET_ADDRSTRLEN] = "?", ms[INET_ADDRSTRLEN] = "?";
        if (getpeername(fd, (struct sockaddr *)&peer, &pl) == 0)
            inet_ntop(AF_INET, &peer.sin_addr, ps, sizeof ps);
        if (getsockname(fd, (struct sockaddr *)&me, &ml) == 0)
            inet_ntop(AF_INET, &me.sin_addr, ms, sizeof ms);
        fprintf(stderr, "master: doorbell: pe 0 on host %s, connected from "
                "%s to %s:%d\n", m->pe_host[0][0] ? m->pe_host[0] : "?", ms,
                ps, port);
    }
}

void pvmrun_check(master *m)
{
    char prog[PATH_MAX + 32], err[2400], name[256];

    if (hosts_load(m, err, sizeof err))
        master_die(m, "%s", err);
    /* a pvmd we start must be able to add the hosts; one we join must
     * be running */
    if (!m->join
        && hosts_check_pvmd_name(m, name, sizeof name, err, sizeof err))
        master_die(m, "%s", err);
    if (m->join && getenv("PVMEPID") == NULL
        && guard_check_join(err, sizeof err))
        master_die(m, "%s", err);
    slave_path(m, prog, sizeof prog);
    if (prog[0] != '/')
        master_die(m, "bad value for '--slave': '%s' (expected an absolute "
                   "path; pvmd does not search $PATH)", prog);
    if (access(prog, X_OK) != 0)
        master_die(m, "cannot find the slave executable '%s': %s (expected "
                   "'slave' beside the master or, installed, "
                   SLAVE_INSTALLED " from the master's directory; or give "
                   "--slave PATH)", prog, strerror(errno));
}

/* The VM name of host h: "." is the master's; a host already in the
 * machine may be known under another name with the same address. */
static int vm_name_of(master_host *h, const char *local,
                      const commpvm_host *vm, int nvm)
{
    int i;

    if (h->local) {
        snprintf(h->vmname, sizeof h->vmname, "%s", local);
        return 0;
    }
    for (i = 0; i < nvm; i++)
        if (strcmp(vm[i].name, h->name) == 0) {
            snprintf(h->vmname, sizeof h->vmname, "%s", vm[i].name);
            return 0;
        }
    for (i = 0; i < nvm; i++) {
        struct in_addr a;
        if (hosts_resolve(vm[i].name, &a) == 0
            && a.s_addr == h->addr.s_addr) {
            snprintf(h->vmname, sizeof h->vmname, "%s", vm[i].name);
            return 0;
        }
    }
    return -1;
}

static const char *add_hint(int code)
{
    switch (code) {
    case COMMPVM_ERR_NOHOST:
        return "the name does not resolve for the master's pvmd";
    case COMMPVM_ERR_CANTSTART:
        return "could not start a pvmd there: check that $PVM_RSH (default "
               "rsh; e.g. PVM_RSH=/usr/bin/ssh with keys) reaches the host "
               "without a password, that pvmd is on the PATH there, that "
               "the login environment there sets PVM_ALLOW_ROOT=1 for "
               "root, and read the pvmd log $PVM_TMP/pvml.<uid>";
    case COMMPVM_ERR_BADPARAM:
        return "bad host options";
    default:
        return "see the pvmd log $PVM_TMP/pvml.<uid>";
    }
}

/* Add the listed hosts to the machine and name each in vmname. */
static void add_hosts(master *m)
{
    commpvm_host *vm;
    char *specs[MASTER_MAX_HOSTS], local[256], err[2400], hint[600];
    int idx[MASTER_MAX_HOSTS], codes[MASTER_MAX_HOSTS], n = 0, nvm, i, k;

    vm = calloc(MASTER_MAX_HOSTS * 4, sizeof *vm);
    if (vm == NULL)
        master_die(m, "out of memory");
    commpvm_host_of(m->mytid, local, sizeof local);
    nvm = commpvm_config(vm, MASTER_MAX_HOSTS * 4, err, sizeof err);
    if (nvm < 0)
        master_die(m, "%s", err);
    for (i = 0; i < m->nhosts; i++) {
        master_host *h = &m->hosts[i];
        if (vm_name_of(h, local, vm, nvm) == 0)
            continue;
        for (k = 0; k < n; k++)         /* listed twice: add once */
            if (strcmp(m->hosts[idx[k]].name, h->name) == 0)
                break;
        if (k == n) {
            idx[n] = i;
            specs[n++] = h->spec;
        }
    }
    if (n > 0) {
        struct in_addr a;
        /* common/pvm-notes.md §7: a loopback master pvmd cannot add anything */
        if (hosts_resolve(local, &a) == 0 && hosts_is_loopback(a)) {
            hosts_loopback_hint(local, hint, sizeof hint);
            master_die(m, "cannot add host '%s': the master's pvmd runs as "
                       "'%s' (%s): %s", m->hosts[idx[0]].name, local,
                       inet_ntoa(a), hint);
        }
        if (m->o.verbose)
            for (k = 0; k < n; k++)
                fprintf(stderr, "master: adding host '%s'\n", specs[k]);
        if (commpvm_add_hosts(specs, n, codes, err, sizeof err))
            master_die(m, "cannot add hosts to the virtual machine: %s",
                       err);
        for (k = 0; k < n; k++) {
            master_host *h = &m->hosts[idx[k]];
            int c = codes[k];
            if (c == 0) {
                h->added = 1;
                continue;
            }
            if (c == COMMPVM_ERR_DUPHOST)
                continue;       /* named below by address */
            if (c == COMMPVM_ERR_IPLOOPBACK) {
                hosts_loopback_hint(local, hint, sizeof hint);
                master_die(m, "%s: cannot add host '%s': %s (%d): %s",
                           h->where, h->name, commpvm_strerror(c), c, hint);
            }
            master_die(m, "%s: cannot add host '%s' to the virtual machine: "
                       "%s (%d): %s", h->where, h->name, commpvm_strerror(c),
                       c, add_hint(c));
        }
        nvm = commpvm_config(vm, MASTER_MAX_HOSTS * 4, err, sizeof err);
        if (nvm < 0)
            master_die(m, "%s", err);
        for (i = 0; i < m->nhosts; i++)
            if (vm_name_of(&m->hosts[i], local, vm, nvm) != 0)
                master_die(m, "%s: host '%s' was not added and is not in "
                           "the virtual machine under another name",
                           m->hosts[i].where, m->hosts[i].name);
    }
    free(vm);
}

/* Spawn the PEs: with hosts, PE i runs on host i mod nhosts (one spawn
 * per host, PvmTaskHost); else PVM places them (PvmTaskDefault). */
static void spawn_pes(master *m, const char *prog)
{
    char err[2400];
    int i, h, got;

    for (i = 0; i < m->o.npes; i++)
        m->tids[i] = 0;
    if (m->nhosts == 0) {
        got = commpvm_spawn(prog, NULL, m->o.npes, m->tids, err,
                            sizeof err);
        for (i = 0; i < m->o.npes; i++)
            m->alive[i] = got > 0 && m->tids[i] > 0;
        m->started = 1;
        if (got != m->o.npes)
            master_die(m, "%s", err);
        return;
    }
    m->started = 1;
    for (h = 0; h < m->nhosts && h < m->o.npes; h++) {
        master_host *hp = &m->hosts[h];
        int want = 0, tids[MSG_MAX_PES], k = 0;
        const char *base = strrchr(prog, '/');
        const char *p = hp->has_ep && base ? base + 1 : prog;

        for (i = h; i < m->o.npes; i += m->nhosts)
            want++;
        got = commpvm_spawn_on(p, NULL, hp->vmname, want, tids, err,
                               sizeof err);
        for (i = h; i < m->o.npes; i += m->nhosts, k++) {
            m->tids[i] = got > 0 && k < want ? tids[k] : 0;
            m->alive[i] = m->tids[i] > 0;
        }
        if (got != want)
            master_die(m, "%s%s", err,
                       hp->has_ep ? " (looked up in the host's ep= path)"
                                  : " (the slave must be at the same path "
                                    "on every host, or give the host an "
                                    "ep= option)");
    }
}

/* Where each PE runs; print it when the PEs span hosts. */
static void report_hosts(master *m)
{
    char line[8192];
    int i, k, distinct = 0;
    size_t l;

    for (i = 0; i < m->o.npes; i++) {
        commpvm_host_of(m->tids[i], m->pe_host[i], sizeof m->pe_host[i]);
        for (k = 0; k < i; k++)
            if (strcmp(m->pe_host[k], m->pe_host[i]) == 0)
                break;
        distinct += k == i;
    }
    m->nvmhosts = distinct;
    if (m->o.quiet || (distinct < 2 && m->nhosts == 0))
        return;
    l = (size_t)snprintf(line, sizeof line, "master: %d PEs on %d host%s:",
                         m->o.npes, distinct, distinct == 1 ? "" : "s");
    for (i = 0; i < m->o.npes && l < sizeof line; i++)
        l += (size_t)snprintf(line + l, sizeof line - l, "%s pe %d on %s",
                              i ? "," : "", i, m->pe_host[i]);
    fprintf(stderr, "%s\n", line);
}

void pvmrun_start(master *m)
{
    commpvm_self self;
    char err[2400], prog[PATH_MAX + 32];
    msg_init in;
    void *buf;
    size_t len;
    int i, tag, port;
    char host[256];
    unsigned char cookie[MSG_COOKIE_LEN];

    slave_path(m, prog, sizeof prog);
    signal(SIGPIPE, SIG_IGN);
    if (hosts_check_pvmd_name(m, host, sizeof host, err, sizeof err)
        && !m->join)
        master_die(m, "%s", err);
    if (!m->join && guard_start(m, err, sizeof err))
        master_die(m, "%s", err);
    if (commpvm_enroll_as(&self, !m->join, host, err, sizeof err))
        master_die(m, "%s", err);
    m->mytid = self.tid;
    m->started_pvmd = self.started_pvmd;
    if (m->started_pvmd)
        guard_pvmd_started(m);
    if (self.is_slave)
        master_die(m, "started by another PVM task (parent t%x); the "
                   "master must be started from a shell or the pvm "
                   "console", self.parent);
    commpvm_catchout(stderr, m->o.verbose);
    if (commpvm_route_set(!m->o.no_direct, m->o.frag_size, err,
                          sizeof err))
        master_die(m, "%s", err);
    m->started = 1;         /* from here master_die cleans up */
    if (m->nhosts > 0)
        add_hosts(m);
    spawn_pes(m, prog);
    for (i = 0; i < m->o.npes; i++) {
        m->pids[i] = commpvm_same_host(m->mytid, m->tids[i])
                         ? commpvm_pid_of(m->tids[i]) : 0;
        guard_tell(m, "pe", m->pids[i]);
    }
    report_hosts(m);
    commpvm_notify_exit(m->tids, m->o.npes, MSG_TAG_EXIT);
    m->c = commpvm_comm_new(COMM_MASTER, m->o.npes, m->tids, m->mytid,
                            MSG_TAG_EXIT);
    if (m->c == NULL || commpvm_shm_set(m->c, !m->o.no_shm))
        master_die(m, "out of memory");
    get_cookie(m, cookie);
    memset(&in, 0, sizeof in);
    in.size = m->o.npes;
    in.master_tid = m->mytid;
    memcpy(in.tids, m->tids, sizeof in.tids);
    in.flags = (m->o.no_zlib ? 0 : MSG_F_ZLIB)
        | (m->o.zlib_local && !m->o.no_zlib ? MSG_F_ZLIB_LOCAL : 0)
        | (m->o.no_direct ? 0 : MSG_F_DIRECT) | (m->o.stats ? MSG_F_STATS
                                                  : 0)
        | (m->o.no_shm ? 0 : MSG_F_SHM);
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
    if (m->o.bell_delay_ms > 0) {
        struct timespec t = { m->o.bell_delay_ms / 1000,
                              (m->o.bell_delay_ms % 1000) * 1000000L };
        fprintf(stderr, "master: doorbell: pe 0 listens on %s:%d; "
                "connecting in %d ms\n", host, port, m->o.bell_delay_ms);
        while (nanosleep(&t, &t) != 0 && errno == EINTR)
            ;
    }
    connect_bell(m, host, port, cookie);
    memset(cookie, 0, sizeof cookie);
    if (m->o.verbose)
        for (i = 0; i < m->o.npes; i++)
            fprintf(stderr, "master: pe %d tid t%x pid %d host %s\n", i,
                    m->tids[i], commpvm_pid_of(m->tids[i]), m->pe_host[i]);
    if (m->o.verbose)
        fprintf(stderr, "master: tid t%x pid %d%s%s%s, doorbell port %d\n",
                m->mytid, (int)getpid(),
                m->started_pvmd ? ", started a private pvmd in " : "",
                m->started_pvmd ? m->vm_dir : "",
                m->started_pvmd ? "" : ", joined a running pvmd", port);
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
    m->own_send = 1;        /* the PEs compose their whole brick until told */
}

int pvmrun_volume_for(master *m, const scene *s, char *err, size_t errlen)
{
    char key[1100];
    vp_volfile vf;

    scene_volume_key(&s->vol, key, sizeof key);
    if (m->started && strcmp(key, m->volkey) == 0)
        return 0;
    if (setup_volfile(s, &vf, err, errlen)
        || setup_bricks(m, s, &vf, err, errlen))
        return -1;
    if (!m->started)
        pvmrun_start(m);
    pvmrun_volume(m);
    snprintf(m->volkey, sizeof m->volkey, "%s", key);
    return 1;
}

void pvmrun_send_frame(master *m, const scene *s, unsigned what)
{
    static msg_frame f;

    if (m->nsent == MASTER_INFLIGHT)
        master_die(m, "internal error: frame %d: %d frames in flight "
                   "already (at most %d)", m->frame + 1, m->nsent,
                   MASTER_INFLIGHT);
    f.frame = ++m->frame;
    f.what = what;
    m->sent_frame[m->nsent].key = setup_view_cuts(m, &s->p);
    if (m->own_send && m->o.npes > 1) {
        f.what |= MSG_FR_OWN;
        f.nown = m->o.npes;
        memcpy(f.own_lo, m->own_lo, sizeof f.own_lo);
        memcpy(f.own_hi, m->own_hi, sizeof f.own_hi);
    }
    m->own_send = 0;
    f.t_sent = clk_real_s();
    msg_pack_frame(&m->sb, &f, &s->p);
    send_pe0(m, MSG_TAG_FRAME, "frame");
    if (m->t_start == 0)
        m->t_start = clk_mono_ms();
    m->sent_frame[m->nsent].frame = f.frame;
    m->sent_frame[m->nsent].width = s->p.width;
    m->sent_frame[m->nsent].height = s->p.height;
    memcpy(m->sent_frame[m->nsent].own_lo, m->own_lo, sizeof m->own_lo);
    memcpy(m->sent_frame[m->nsent].own_hi, m->own_hi, sizeof m->own_hi);
    m->nsent++;
}

void pvmrun_recv_image(master *m, msg_image *img)
{
    char err[256], during[64];
    void *buf;
    size_t len;
    int tag, want = m->sent_frame[0].frame;
    int w = m->sent_frame[0].width, h = m->sent_frame[0].height;

    snprintf(during, sizeof during, "frame %d", want);
    recv_or_die(m, COMM_ANY, MSG_TAG_IMAGE, m->o.timeout_s * 1000, during,
                &buf, &len, &tag);
    if (msg_unpack_image(img, buf, len, err, sizeof err))
        master_die(m, "pe 0: %s", err);
    if (img->frame != want || img->width != w || img->height != h)
        master_die(m, "pe 0 sent frame %d (%dx%d) for frame %d (%dx%d)",
                   img->frame, img->width, img->height, want, w, h);
    if (!(img->imbalance >= 1))     /* not measured by the PEs */
        img->imbalance = m->imbalance;
    memcpy(m->recv_lo, m->sent_frame[0].own_lo, sizeof m->recv_lo);
    memcpy(m->recv_hi, m->sent_frame[0].own_hi, sizeof m->recv_hi);
    m->recv_key = m->sent_frame[0].key;
    m->nsent--;
    memmove(&m->sent_frame[0], &m->sent_frame[1],
            (size_t)m->nsent * sizeof m->sent_frame[0]);
}

void pvmrun_frame(master *m, const scene *s, unsigned what, msg_image *img)
{
    pvmrun_send_frame(m, s, what);
    if (m->nsent != 1)      /* the caller drains the pipeline first */
        master_die(m, "internal error: frame %d sent with %d frames in "
                   "flight (expected none)", m->frame, m->nsent - 1);
    pvmrun_recv_image(m, img);
}

/* Wait until every slave still alive has exited (or the deadline). */
static int wait_exits(master *m, int timeout_ms)
{
    double deadline = clk_mono_ms() + timeout_ms;
    int left = 0, i;

    for (i = 0; i < m->o.npes; i++)
        left += m->alive[i];
    while (left > 0) {
        void *buf;
        size_t len;
        int from, tag, rc;
        int ms = (int)(deadline - clk_mono_ms());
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
    char *added[MASTER_MAX_HOSTS];
    int n = 0, i;

    if (m->bell >= 0)
        close(m->bell);
    m->bell = -1;
    /* someone else's machine: take back only the hosts this run added */
    for (i = 0; i < m->nhosts; i++)
        if (m->hosts[i].added && !m->started_pvmd)
            added[n++] = m->hosts[i].name;
    if (n > 0)
        commpvm_del_hosts(added, n);
    if (m->started_pvmd)
        commpvm_halt();
    else
        commpvm_exit();
    guard_finish(m);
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
    if (m->c && wait_exits(m, 3000) > 0) {
        /* SIGTERM does not end a stopped PE: kill the local ones */
        for (i = 0; i < m->o.npes; i++)
            if (m->alive[i] && m->pids[i] > 0)
                kill(m->pids[i], SIGKILL);
        wait_exits(m, 2000);
    }
    leave_vm(m);
}
