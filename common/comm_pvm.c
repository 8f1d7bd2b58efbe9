/*
 * comm_pvm.c: the PVM 3 transport behind comm.h, and the task management
 * the master and the slaves need (enroll, start/halt a private pvmd,
 * spawn, exit notifications, output catching).  The only file that
 * includes pvm3.h; linked only by bin/master and bin/slave.
 *
 * Receives use a custom matching function (pvm_recvf) that accepts the
 * wanted source and tag OR a PvmTaskExit notification, so a PE blocked
 * on a partner that died wakes up at once instead of hanging.  Sends
 * pack large payloads with PvmDataInPlace (one fragment, no copy; see
 * common/pvm-notes.md §3: 8-25x faster than the default packing) and small
 * ones with PvmDataRaw.
 *
 * With shared memory on (commpvm_shm_set), a payload of COMM_SHM_MIN
 * bytes or more for a task on this host goes through a shared memory
 * slot (comm_shm.c) and the PVM message carries only its reference,
 * under the tag plus COMM_SHM_TAG; the receive returns a pointer into
 * the slot, released at the next receive.  Across hosts, and when all
 * slots toward a peer are still held, payloads travel inline as before.
 */
#include <errno.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/time.h>
#include <unistd.h>

#include <pvm3.h>

#include "comm_pvm.h"
#include "comm_shm.h"

#define INPLACE_MIN 16384   /* bytes: below this Raw packing is faster */

static const struct {
    int code;
    const char *name;
} pvm_errs[] = {
    { PvmOk, "PvmOk" }, { PvmBadParam, "PvmBadParam" },
    { PvmMismatch, "PvmMismatch" }, { PvmOverflow, "PvmOverflow" },
    { PvmNoData, "PvmNoData" }, { PvmNoHost, "PvmNoHost" },
    { PvmNoFile, "PvmNoFile (no such executable)" },
    { PvmNoMem, "PvmNoMem" }, { PvmBadMsg, "PvmBadMsg" },
    { PvmSysErr, "PvmSysErr (pvmd not responding)" },
    { PvmNoBuf, "PvmNoBuf" }, { PvmNoSuchBuf, "PvmNoSuchBuf" },
    { PvmNullGroup, "PvmNullGroup" }, { PvmDupGroup, "PvmDupGroup" },
    { PvmNoGroup, "PvmNoGroup" }, { PvmNotInGroup, "PvmNotInGroup" },
    { PvmNoInst, "PvmNoInst" }, { PvmHostFail, "PvmHostFail" },
    { PvmNoParent, "PvmNoParent" }, { PvmNotImpl, "PvmNotImpl" },
    { PvmDSysErr, "PvmDSysErr" }, { PvmBadVersion, "PvmBadVersion" },
    { PvmOutOfRes, "PvmOutOfRes" }, { PvmDupHost, "PvmDupHost" },
    { PvmCantStart, "PvmCantStart" }, { PvmAlready, "PvmAlready" },
    { PvmNoTask, "PvmNoTask" }, { PvmNotFound, "PvmNotFound" },
    { PvmExists, "PvmExists" },
    { PvmParentNotSet, "PvmParentNotSet" },
    { PvmIPLoopback, "PvmIPLoopback" },
};

const char *commpvm_strerror(int code)
{
    size_t i;
    for (i = 0; i < sizeof pvm_errs / sizeof pvm_errs[0]; i++)
        if (pvm_errs[i].code == code)
            return pvm_errs[i].name;
    return "unknown PVM error";
}

/* Is a pvmd address file present for this user (PVM_TMP or /tmp)? */
static int pvmd_file_exists(void)
{
    const char *tmp = getenv("PVM_TMP");
    const char *vmid = getenv("PVM_VMID");
    char path[1200];
    struct stat st;

    if (tmp == NULL || tmp[0] == '\0')
        tmp = "/tmp";
    if (vmid && vmid[0])
        snprintf(path, sizeof path, "%s/pvmd.%u.%s", tmp,
                 (unsigned)getuid(), vmid);
    else
        snprintf(path, sizeof path, "%s/pvmd.%u", tmp, (unsigned)getuid());
    return stat(path, &st) == 0;
}

_Static_assert(COMMPVM_ERR_BADPARAM == PvmBadParam
               && COMMPVM_ERR_NOHOST == PvmNoHost
               && COMMPVM_ERR_NOFILE == PvmNoFile
               && COMMPVM_ERR_DUPHOST == PvmDupHost
               && COMMPVM_ERR_CANTSTART == PvmCantStart
               && COMMPVM_ERR_IPLOOPBACK == PvmIPLoopback,
               "comm.h's copies of PVM error codes differ from pvm3.h");

int commpvm_pvmd_running(void)
{
    return pvmd_file_exists();
}

int commpvm_enroll(commpvm_self *self, int start_pvmd, char *err,
                   size_t errlen)
{
    return commpvm_enroll_as(self, start_pvmd, NULL, err, errlen);
}

int commpvm_enroll_as(commpvm_self *self, int start_pvmd,
                      const char *pvmd_name, char *err, size_t errlen)
{
    int rc;

    memset(self, 0, sizeof *self);
    if (getenv("PVM_ROOT") == NULL)
        setenv("PVM_ROOT", "/usr/lib/pvm3", 0);
    pvm_setopt(PvmAutoErr, 0);
    if (start_pvmd && !pvmd_file_exists()) {
        /* one token: "-n", "name" as two fails (common/pvm-notes.md §1.1) */
        char opt[300];
        char *argv[2];
        if (pvmd_name == NULL || pvmd_name[0] == '\0')
            pvmd_name = "localhost";
        snprintf(opt, sizeof opt, "-n%s", pvmd_name);
        argv[0] = opt;
        argv[1] = NULL;
        rc = pvm_start_pvmd(1, argv, 1);
        if (rc < 0 && rc != PvmDupHost) {
            snprintf(err, errlen, "cannot start a pvmd as host '%s': %s "
                     "(%d)%s", pvmd_name, commpvm_strerror(rc), rc,
                     rc == PvmCantStart ? " (does the name resolve?)"
                                        : "");
            return COMM_ERR_SYS;
        }
        self->started_pvmd = rc == 0;
    }
    rc = pvm_mytid();
    if (rc < 0) {
        snprintf(err, errlen, "cannot join the virtual machine: %s (%d)%s",
                 commpvm_strerror(rc), rc,
                 start_pvmd ? "" : " (is a pvmd running?)");
        return COMM_ERR_SYS;
    }
    self->tid = rc;
    self->parent = pvm_parent();
    self->is_slave = self->parent > 0;
    return 0;
}

int commpvm_route_set(int direct, int frag, char *err, size_t errlen)
{
    int rc = pvm_setopt(PvmRoute, direct ? PvmRouteDirect : PvmAllowDirect);
    if (rc < 0) {
        snprintf(err, errlen, "pvm_setopt(PvmRoute): %s",
                 commpvm_strerror(rc));
        return COMM_ERR_SYS;
    }
    if (frag > 0) {
        rc = pvm_setopt(PvmFragSize, frag);
        if (rc < 0) {
            snprintf(err, errlen, "pvm_setopt(PvmFragSize, %d): %s", frag,
                     commpvm_strerror(rc));
            return COMM_ERR_SYS;
        }
    }
    return 0;
}

void commpvm_catchout(void *stream, int show_tids)
{
    /* PvmShowTids also prints the [tNNNN] BEGIN / EOF markers */
    pvm_setopt(PvmShowTids, show_tids ? 1 : 0);
    pvm_catchout((FILE *)stream);
}

int commpvm_spawn(const char *prog, char **argv, int n, int *tids,
                  char *err, size_t errlen)
{
    return commpvm_spawn_on(prog, argv, NULL, n, tids, err, errlen);
}

int commpvm_spawn_on(const char *prog, char **argv, const char *host,
                     int n, int *tids, char *err, size_t errlen)
{
    int got, i;
    char on[300] = "";

    if (host)
        snprintf(on, sizeof on, " on host '%s'", host);
    /* a bare name is looked up by the host's pvmd in its ep= path */
    if (prog[0] != '/' && (host == NULL || strchr(prog, '/') != NULL)) {
        snprintf(err, errlen, "cannot spawn '%s'%s: not an absolute path "
                 "(pvmd does not search $PATH)", prog, on);
        return COMM_ERR_ARG;
    }
    if (prog[0] == '/' && access(prog, X_OK) != 0) {
        snprintf(err, errlen, "cannot spawn '%s': %s", prog,
                 strerror(errno));
        return COMM_ERR_ARG;
    }
    got = pvm_spawn((char *)prog, argv,
                    host ? PvmTaskHost : PvmTaskDefault, (char *)host, n,
                    tids);
    if (got < 0) {
        snprintf(err, errlen, "cannot spawn '%s'%s: %s (%d)", prog, on,
                 commpvm_strerror(got), got);
        return COMM_ERR_SYS;
    }
    if (got < n) {
        int code = 0;
        for (i = 0; i < n; i++)
            if (tids[i] < 0) {
                code = tids[i];
                break;
            }
        snprintf(err, errlen, "cannot spawn '%s'%s: started %d of %d "
                 "tasks: %s (%d)", prog, on, got, n, commpvm_strerror(code),
                 code);
        return got;
    }
    return got;
}

int commpvm_add_hosts(char **names, int n, int *codes, char *err,
                      size_t errlen)
{
    int rc, i;

    for (i = 0; i < n; i++)
        codes[i] = 0;
    /* rc: how many were added; codes[i]: the new pvmd's tid or an error
     * for that host.  rc < 0: the request itself failed (codes unset) */
    rc = pvm_addhosts(names, n, codes);
    if (rc < 0) {
        snprintf(err, errlen, "pvm_addhosts: %s (%d)", commpvm_strerror(rc),
                 rc);
        return COMM_ERR_SYS;
    }
    for (i = 0; i < n; i++)
        if (codes[i] > 0)
            codes[i] = 0;
    return 0;
}

void commpvm_del_hosts(char **names, int n)
{
    int *codes = calloc((size_t)(n > 0 ? n : 1), sizeof *codes);
    if (codes && n > 0)
        pvm_delhosts(names, n, codes);
    free(codes);
}

int commpvm_config(commpvm_host *hosts, int max, char *err, size_t errlen)
{
    struct pvmhostinfo *hi = NULL;
    int nhost = 0, narch = 0, rc, i;

    rc = pvm_config(&nhost, &narch, &hi);
    if (rc < 0) {
        snprintf(err, errlen, "pvm_config: %s (%d)", commpvm_strerror(rc),
                 rc);
        return COMM_ERR_SYS;
    }
    for (i = 0; i < nhost && i < max; i++) {
        hosts[i].dtid = hi[i].hi_tid;
        snprintf(hosts[i].name, sizeof hosts[i].name, "%s",
                 hi[i].hi_name ? hi[i].hi_name : "?");
        snprintf(hosts[i].arch, sizeof hosts[i].arch, "%s",
                 hi[i].hi_arch ? hi[i].hi_arch : "?");
    }
    return nhost;
}

int commpvm_host_of(int tid, char *name, size_t len)
{
    struct pvmhostinfo *hi = NULL;
    int nhost = 0, narch = 0, dtid = pvm_tidtohost(tid), i;

    snprintf(name, len, "?");
    if (dtid <= 0 || pvm_config(&nhost, &narch, &hi) < 0)
        return -1;
    for (i = 0; i < nhost; i++)
        if (hi[i].hi_tid == dtid && hi[i].hi_name) {
            snprintf(name, len, "%s", hi[i].hi_name);
            return 0;
        }
    return -1;
}

int commpvm_notify_exit(const int *tids, int n, int tag)
{
    int rc = pvm_notify(PvmTaskExit, tag, n, (int *)tids);
    return rc < 0 ? COMM_ERR_SYS : 0;
}

void commpvm_kill(int tid)
{
    if (tid > 0)
        pvm_kill(tid);
}

void commpvm_exit(void)
{
    pvm_catchout(NULL);
    pvm_exit();
}

void commpvm_halt(void)
{
    signal(SIGTERM, SIG_IGN);
    pvm_catchout(NULL);
    pvm_halt();
}

/* ---- the communicator ---- */

/* The PVM tag of a message that carries a comm_shm_ref: the comm tag
 * plus this bit (comm tags stay below it). */
#define COMM_SHM_TAG (1 << 20)
_Static_assert(COMM_TAG_MAX < COMM_SHM_TAG, "comm tags reach COMM_SHM_TAG");

typedef struct pvm_comm {
    comm c;                 /* first: comm* is a pvm_comm* */
    int *tids;              /* size entries, owned */
    int master;             /* master tid */
    int exit_tag;
    int dead;               /* tid seen in the last exit notification */
    unsigned char *buf;     /* last received payload, owned, reused */
    size_t cap;
    comm_shm *shm;          /* owned; NULL: shared memory off */
    unsigned char *local;   /* size + 1 flags, owned: peer (rank, [size]
                               the master) runs on my host */
    void *held;             /* the last receive's payload when it lies
                               in a shared memory slot, else NULL */
    size_t held_len;
    commpvm_shm_stats st;
} pvm_comm;

/* Matching state for pvm_recvf (libpvm is single-threaded). */
static int match_exit_tag = -1;

static int comm_match(int mid, int tid, int tag)
{
    int len, mtag, src;

    if (pvm_bufinfo(mid, &len, &mtag, &src) < 0)
        return 0;
    if (mtag == match_exit_tag && match_exit_tag > 0)
        return 1;
    if (mtag & COMM_SHM_TAG)        /* a reference: match its comm tag */
        mtag &= ~COMM_SHM_TAG;
    if ((tid == -1 || tid == src) && (tag == -1 || tag == mtag))
        return 1;
    return 0;
}

/* Index of a rank in pc->local and the shm peers: [size] the master. */
static int peer_of(const pvm_comm *pc, int rank)
{
    if (rank == COMM_MASTER)
        return pc->c.size;
    return rank >= 0 && rank < pc->c.size ? rank : -1;
}

static int tid_of(const pvm_comm *pc, int rank)
{
    if (rank == COMM_MASTER)
        return pc->master;
    if (rank == COMM_ANY)
        return -1;
    if (rank >= 0 && rank < pc->c.size)
        return pc->tids[rank];
    return 0;
}

int commpvm_rank_of(const comm *c, int tid)
{
    const pvm_comm *pc = (const pvm_comm *)c;
    int i;
    if (tid == pc->master)
        return COMM_MASTER;
    for (i = 0; i < c->size; i++)
        if (pc->tids[i] == tid)
            return i;
    return COMM_ANY;
}

/* Give the slot the last receive returned back to its sender. */
static void held_release(pvm_comm *pc)
{
    if (pc->held)
        comm_shm_release(pc->shm);
    pc->held = NULL;
}

/* Make pc->buf hold n bytes and a 0; 0 or -1. */
static int buf_grow(pvm_comm *pc, size_t n)
{
    unsigned char *q;

    if (n + 1 <= pc->cap)
        return 0;
    q = realloc(pc->buf, n + 1);
    if (q == NULL)
        return -1;
    pc->buf = q;
    pc->cap = n + 1;
    return 0;
}

const void *commpvm_last_payload(const comm *c)
{
    const pvm_comm *pc = (const pvm_comm *)c;
    return pc->held ? pc->held : pc->buf;
}

int commpvm_buf_swap(comm *c, void **buf, size_t *cap)
{
    pvm_comm *pc = (pvm_comm *)c;
    unsigned char *b;
    size_t n;

    if (pc->held) {
        /* a slot is the sender's: the caller gets a copy it can own */
        if (buf_grow(pc, pc->held_len)) {
            snprintf(c->err, sizeof c->err, "no memory for a copy of %zu "
                     "bytes", pc->held_len);
            return COMM_ERR_NOMEM;
        }
        memcpy(pc->buf, pc->held, pc->held_len + 1);
        held_release(pc);
    }
    b = pc->buf;
    n = pc->cap;

    pc->buf = *buf;
    pc->cap = *buf ? *cap : 0;
    *buf = b;
    *cap = n;
    return 0;
}

int commpvm_dead_tid(const comm *c)
{
    return ((const pvm_comm *)c)->dead;
}

static int pvm_comm_send(comm *c, int dest, int tag, const void *buf,
                         size_t len)
{
    pvm_comm *pc = (pvm_comm *)c;
    int tid = tid_of(pc, dest), rc;

    if (tid <= 0 || tag < 1 || tag > COMM_TAG_MAX || len > 0x7fff0000u) {
        snprintf(c->err, sizeof c->err, "send: bad destination %d, tag %d "
                 "or length %zu", dest, tag, len);
        return COMM_ERR_ARG;
    }
    if (pc->shm && len >= COMM_SHM_MIN && pc->local[peer_of(pc, dest)]) {
        comm_shm_ref ref;
        char e[200];
        /* built in the room send_space gave: no copy */
        rc = comm_shm_commit(pc->shm, peer_of(pc, dest), buf, len, &ref);
        if (rc == 0)
            rc = comm_shm_put(pc->shm, peer_of(pc, dest), buf, len, &ref, e,
                              sizeof e);
        if (rc == 1) {
            rc = pvm_initsend(PvmDataRaw);
            if (rc >= 0)
                rc = pvm_pkbyte((char *)&ref, (int)sizeof ref, 1);
            if (rc >= 0)
                rc = pvm_send(tid, tag | COMM_SHM_TAG);
            if (rc >= 0) {
                pc->st.shm_msgs++;
                pc->st.shm_bytes += len;
                return 0;
            }
            snprintf(c->err, sizeof c->err, "pvm_send of a shared memory "
                     "reference to t%x (tag %d, %zu bytes): %s", tid, tag,
                     len, commpvm_strerror(rc));
            return COMM_ERR_SYS;
        }
        pc->st.inline_msgs++;   /* slots held: this one goes inline */
    }
    rc = pvm_initsend(len >= INPLACE_MIN ? PvmDataInPlace : PvmDataRaw);
    if (rc >= 0 && len > 0)
        rc = pvm_pkbyte((char *)buf, (int)len, 1);
    if (rc >= 0)
        rc = pvm_send(tid, tag);
    if (rc < 0) {
        snprintf(c->err, sizeof c->err, "pvm_send to t%x (tag %d, %zu "
                 "bytes): %s", tid, tag, len, commpvm_strerror(rc));
        return COMM_ERR_SYS;
    }
    return 0;
}

/* comm.send_space: a shared memory slot for a big payload to a task on
 * my host, else NULL. */
static void *pvm_comm_space(comm *c, int dest, size_t len)
{
    pvm_comm *pc = (pvm_comm *)c;
    int peer = peer_of(pc, dest);
    char e[200];

    if (pc->shm == NULL || len < COMM_SHM_MIN || peer < 0
        || !pc->local[peer])
        return NULL;
    return comm_shm_reserve(pc->shm, peer, len, e, sizeof e);
}

/* pvm_comm_recv for a message bufid that carries a shared memory
 * reference: *buf points into the slot, held until the next receive. */
static int shm_take(pvm_comm *pc, int bufid, int blen, int btag, int bsrc,
                    void **buf, size_t *len, int *from, int *got_tag)
{
    comm *c = &pc->c;
    comm_shm_ref ref;
    int rank = commpvm_rank_of(c, bsrc), rc;
    char e[200];

    memset(&ref, 0, sizeof ref);
    rc = blen == (int)sizeof ref ? pvm_upkbyte((char *)&ref, blen, 1) : -1;
    pvm_freebuf(bufid);
    if (rc < 0 || pc->shm == NULL || peer_of(pc, rank) < 0) {
        snprintf(c->err, sizeof c->err, "recv: bad shared memory reference "
                 "from t%x (%d bytes, expected %zu, from a peer with "
                 "shared memory on)", bsrc, blen, sizeof ref);
        return COMM_ERR_ARG;
    }
    rc = comm_shm_get(pc->shm, peer_of(pc, rank), &ref, buf, e, sizeof e);
    if (rc) {
        snprintf(c->err, sizeof c->err, "recv from t%x: %s", bsrc, e);
        return rc;
    }
    pc->held = *buf;
    pc->held_len = (size_t)ref.len;
    *len = (size_t)ref.len;
    if (from)
        *from = rank;
    if (got_tag)
        *got_tag = btag & ~COMM_SHM_TAG;
    return 0;
}

static int pvm_comm_recv(comm *c, int src, int tag, int timeout_ms,
                         void **buf, size_t *len, int *from, int *got_tag)
{
    pvm_comm *pc = (pvm_comm *)c;
    int tid = tid_of(pc, src), bufid, blen, btag, bsrc, rc;

    if (tid == 0) {
        snprintf(c->err, sizeof c->err, "recv: bad source %d", src);
        return COMM_ERR_ARG;
    }
    match_exit_tag = pc->exit_tag;
    if (timeout_ms >= 0) {
        struct timeval tv;
        tv.tv_sec = timeout_ms / 1000;
        tv.tv_usec = (timeout_ms % 1000) * 1000;
        bufid = pvm_trecv(tid, tag, &tv);
    } else {
        bufid = pvm_recv(tid, tag);
    }
    if (bufid == 0) {
        snprintf(c->err, sizeof c->err, "nothing received within %d ms",
                 timeout_ms);
        return COMM_ERR_TIMEOUT;
    }
    if (bufid < 0) {
        snprintf(c->err, sizeof c->err, "pvm_recv: %s (%d)",
                 commpvm_strerror(bufid), bufid);
        return COMM_ERR_SYS;
    }
    pvm_bufinfo(bufid, &blen, &btag, &bsrc);
    if (btag == pc->exit_tag && pc->exit_tag > 0) {
        int dead = 0;
        pvm_upkint(&dead, 1, 1);
        pvm_freebuf(bufid);
        pc->dead = dead;
        if (from)
            *from = commpvm_rank_of(c, dead);
        if (got_tag)
            *got_tag = btag;
        snprintf(c->err, sizeof c->err, "task t%x exited", dead);
        return COMM_ERR_PEER_DIED;
    }
    /* the payload before is no longer needed: its slot goes back */
    held_release(pc);
    if (btag & COMM_SHM_TAG)
        return shm_take(pc, bufid, blen, btag, bsrc, buf, len, from,
                        got_tag);
    if (buf_grow(pc, (size_t)blen)) {
        pvm_freebuf(bufid);
        snprintf(c->err, sizeof c->err, "recv: no memory for %d bytes",
                 blen);
        return COMM_ERR_NOMEM;
    }
    rc = blen > 0 ? pvm_upkbyte((char *)pc->buf, blen, 1) : 0;
    pvm_freebuf(bufid);
    if (rc < 0) {
        snprintf(c->err, sizeof c->err, "pvm_upkbyte of %d bytes from t%x: "
                 "%s", blen, bsrc, commpvm_strerror(rc));
        return COMM_ERR_SYS;
    }
    pc->buf[blen] = 0;
    *buf = pc->buf;
    *len = (size_t)blen;
    if (from)
        *from = commpvm_rank_of(c, bsrc);
    if (got_tag)
        *got_tag = btag;
    return 0;
}

comm *commpvm_comm_new(int rank, int size, const int *tids, int master,
                       int exit_tag)
{
    pvm_comm *pc = calloc(1, sizeof *pc);

    if (pc == NULL || size < 0)
        goto out_free;
    pc->tids = calloc((size_t)size + 1, sizeof *pc->tids);
    if (pc->tids == NULL)
        goto out_free;
    if (size > 0)
        memcpy(pc->tids, tids, (size_t)size * sizeof *tids);
    pc->master = master;
    pc->exit_tag = exit_tag;
    pc->c.rank = rank;
    pc->c.size = size;
    pc->c.send = pvm_comm_send;
    pc->c.recv = pvm_comm_recv;
    pc->c.send_space = pvm_comm_space;
    pc->c.impl = pc;
    /* our matcher stays installed: it is the default one plus exit
     * notifications */
    match_exit_tag = exit_tag;
    pvm_recvf(comm_match);
    return &pc->c;
out_free:
    if (pc)
        free(pc->tids);
    free(pc);
    return NULL;
}

void commpvm_comm_free(comm *c)
{
    pvm_comm *pc = (pvm_comm *)c;
    if (pc == NULL)
        return;
    comm_shm_free(pc->shm);
    free(pc->local);
    free(pc->tids);
    free(pc->buf);
    free(pc);
}

int commpvm_shm_set(comm *c, int on)
{
    pvm_comm *pc = (pvm_comm *)c;
    int me = pvm_mytid(), i;

    held_release(pc);
    comm_shm_free(pc->shm);
    pc->shm = NULL;
    free(pc->local);
    pc->local = NULL;
    if (!on)
        return 0;
    pc->local = calloc((size_t)c->size + 1, 1);
    pc->shm = comm_shm_new(c->size + 1);
    if (pc->local == NULL || pc->shm == NULL) {
        comm_shm_free(pc->shm);
        pc->shm = NULL;
        snprintf(c->err, sizeof c->err, "out of memory for shared memory "
                 "slots");
        return COMM_ERR_NOMEM;
    }
    for (i = 0; i <= c->size; i++) {
        int tid = i == c->size ? pc->master : pc->tids[i];
        pc->local[i] = tid != me && commpvm_same_host(me, tid);
    }
    return 0;
}

void commpvm_shm_stats_get(const comm *c, commpvm_shm_stats *st)
{
    const pvm_comm *pc = (const pvm_comm *)c;

    *st = pc->st;
    st->mapped_bytes = pc->shm ? comm_shm_mapped(pc->shm, &st->slots_made,
                                                 &st->slots_opened)
                               : 0;
}

/* pid of a task on this VM (for diagnostics and tests), or -1. */
int commpvm_pid_of(int tid)
{
    struct pvmtaskinfo *ti;
    int n = 0;
    if (pvm_tasks(tid, &n, &ti) < 0 || n < 1)
        return -1;
    return ti[0].ti_pid;
}

int commpvm_same_host(int tid_a, int tid_b)
{
    int ha = pvm_tidtohost(tid_a), hb = pvm_tidtohost(tid_b);
    return ha > 0 && ha == hb;
}
