/*
 * comm_shm.c: payload slots in anonymous shared memory between the
 * processes of one host (see comm_shm.h).
 *
 * A slot file holds a 64-byte control block (struct slot_ctl) and then
 * the payload.  Its busy word is set by the sender before it writes and
 * cleared by the receiver (release store) when it is done; the sender
 * reads it with an acquire load before it writes again, so it never
 * overwrites bytes the receiver may still read.
 */
#include <errno.h>
#include <fcntl.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include "comm_shm.h"

#define CTL_BYTES 64
#define SLOT_NAME "pvr-shm"     /* shown as /memfd:pvr-shm in /proc */

typedef struct slot_ctl {
    _Atomic uint32_t busy;      /* 1: written, not yet released */
    uint32_t magic;             /* COMM_SHM_MAGIC */
    uint64_t gen;               /* the file's number (comm_shm_ref.gen) */
    uint64_t cap;               /* payload capacity, bytes */
} slot_ctl;

_Static_assert(sizeof(slot_ctl) <= CTL_BYTES, "slot control too large");

/* One mapped slot file: mine (tx, fd kept open for the receiver to
 * open) or a peer's (rx, fd closed once mapped). */
typedef struct slot {
    unsigned char *map;         /* owned mapping, NULL when none */
    size_t maplen;
    int fd;                     /* tx: the file, -1 when none */
    int pid;                    /* rx: the sender's pid */
    uint64_t gen;
    uint64_t cap;
} slot;

struct comm_shm {
    int npeers;
    slot *tx;                   /* npeers * COMM_SHM_SLOTS, owned */
    slot *rx;                   /* npeers * COMM_SHM_SLOTS, owned */
    slot_ctl *held;             /* rx: the slot the last get returned */
    slot *resv;                 /* tx: the slot comm_shm_reserve gave */
    int resv_peer, resv_slot;
    uint64_t made;              /* slot files made (tx) */
    uint64_t opened;            /* peers' slot files mapped (rx) */
    uint64_t next_gen;
};

static void slot_drop(slot *sl)
{
    if (sl->map)
        munmap(sl->map, sl->maplen);
    if (sl->fd >= 0)
        close(sl->fd);
    memset(sl, 0, sizeof *sl);
    sl->fd = -1;
}

comm_shm *comm_shm_new(int npeers)
{
    comm_shm *s;
    size_t n, i;

    if (npeers < 1)
        return NULL;
    n = (size_t)npeers * COMM_SHM_SLOTS;
    s = calloc(1, sizeof *s);
    if (s == NULL)
        return NULL;
    s->npeers = npeers;
    s->tx = calloc(n, sizeof *s->tx);
    s->rx = calloc(n, sizeof *s->rx);
    if (s->tx == NULL || s->rx == NULL) {
        free(s->tx);
        free(s->rx);
        free(s);
        return NULL;
    }
    for (i = 0; i < n; i++)
        s->tx[i].fd = s->rx[i].fd = -1;
    s->next_gen = 1;
    return s;
}

void comm_shm_free(comm_shm *s)
{
    size_t n, i;

    if (s == NULL)
        return;
    comm_shm_release(s);
    n = (size_t)s->npeers * COMM_SHM_SLOTS;
    for (i = 0; i < n; i++) {
        slot_drop(&s->tx[i]);
        slot_drop(&s->rx[i]);
    }
    free(s->tx);
    free(s->rx);
    free(s);
}

static slot_ctl *ctl_of(const slot *sl)
{
    return (slot_ctl *)(void *)sl->map;
}

/* Make sl a fresh file with room for need payload bytes (and the 0 after
 * them), pages populated; 0, or -1 with err. */
static int slot_make(comm_shm *s, slot *sl, size_t need, char *err,
                     size_t errlen)
{
    long pg = sysconf(_SC_PAGESIZE);
    size_t page = pg > 0 ? (size_t)pg : 4096, cap, len;
    slot_ctl *c;
    int fd;

    /* a quarter more: pieces change size with the view */
    cap = need + need / 4;
    len = (CTL_BYTES + cap + 1 + page - 1) / page * page;
    cap = len - CTL_BYTES - 1;
    fd = memfd_create(SLOT_NAME, MFD_CLOEXEC);
    if (fd < 0) {
        snprintf(err, errlen, "memfd_create: %s", strerror(errno));
        return -1;
    }
    if (ftruncate(fd, (off_t)len) != 0) {
        snprintf(err, errlen, "ftruncate of a %zu-byte slot: %s", len,
                 strerror(errno));
        close(fd);
        return -1;
    }
    slot_drop(sl);
    sl->map = mmap(NULL, len, PROT_READ | PROT_WRITE,
                   MAP_SHARED | MAP_POPULATE, fd, 0);
    if (sl->map == MAP_FAILED) {
        sl->map = NULL;
        snprintf(err, errlen, "mmap of a %zu-byte slot: %s", len,
                 strerror(errno));
        close(fd);
        return -1;
    }
    sl->maplen = len;
    sl->fd = fd;
    s->made++;
    sl->gen = s->next_gen++;
    sl->cap = cap;
    c = ctl_of(sl);
    c->magic = COMM_SHM_MAGIC;
    c->gen = sl->gen;
    c->cap = cap;
    atomic_store_explicit(&c->busy, 0, memory_order_release);
    return 0;
}

static int slot_free_now(const slot *sl)
{
    return sl->map == NULL
        || atomic_load_explicit(&ctl_of(sl)->busy, memory_order_acquire)
               == 0;
}

void *comm_shm_reserve(comm_shm *s, int peer, size_t len, char *err,
                       size_t errlen)
{
    slot *base;
    int k, pick = -1;

    s->resv = NULL;
    if (peer < 0 || peer >= s->npeers) {
        snprintf(err, errlen, "shared memory: bad peer %d (expected "
                 "0..%d)", peer, s->npeers - 1);
        return NULL;
    }
    base = s->tx + (size_t)peer * COMM_SHM_SLOTS;
    /* a released slot that fits; else a released (or unused) one to
     * grow, the largest, so that small ones stay for small payloads */
    for (k = 0; k < COMM_SHM_SLOTS; k++)
        if (base[k].map && base[k].cap >= len && slot_free_now(&base[k])
            && (pick < 0 || base[k].cap < base[pick].cap))
            pick = k;
    if (pick < 0) {
        for (k = 0; k < COMM_SHM_SLOTS; k++)
            if (slot_free_now(&base[k])
                && (pick < 0 || base[k].cap > base[pick].cap))
                pick = k;
        if (pick < 0) {
            snprintf(err, errlen, "shared memory: all %d slots toward "
                     "peer %d are held", COMM_SHM_SLOTS, peer);
            return NULL;
        }
        if (slot_make(s, &base[pick], len, err, errlen))
            return NULL;
    }
    s->resv = &base[pick];
    s->resv_peer = peer;
    s->resv_slot = pick;
    return s->resv->map + CTL_BYTES;
}

int comm_shm_commit(comm_shm *s, int peer, const void *data, size_t len,
                    comm_shm_ref *ref)
{
    slot *sl = s->resv;

    if (sl == NULL || peer != s->resv_peer || data != sl->map + CTL_BYTES
        || len > sl->cap)
        return 0;
    s->resv = NULL;
    atomic_store_explicit(&ctl_of(sl)->busy, 1, memory_order_relaxed);
    sl->map[CTL_BYTES + len] = 0;
    /* the bytes before the reference that tells the receiver of them */
    atomic_thread_fence(memory_order_release);
    memset(ref, 0, sizeof *ref);
    ref->magic = COMM_SHM_MAGIC;
    ref->pid = (int32_t)getpid();
    ref->fd = sl->fd;
    ref->slot = (uint32_t)s->resv_slot;
    ref->gen = sl->gen;
    ref->cap = sl->cap;
    ref->len = len;
    return 1;
}

int comm_shm_put(comm_shm *s, int peer, const void *buf, size_t len,
                 comm_shm_ref *ref, char *err, size_t errlen)
{
    void *d;

    if (peer < 0 || peer >= s->npeers) {
        snprintf(err, errlen, "shared memory: bad peer %d (expected "
                 "0..%d)", peer, s->npeers - 1);
        return COMM_ERR_ARG;
    }
    d = comm_shm_reserve(s, peer, len, err, errlen);
    if (d == NULL)
        return 0;
    if (len)
        memcpy(d, buf, len);
    return comm_shm_commit(s, peer, d, len, ref);
}

/* Map the sender's slot file ref names into sl; 0 or COMM_ERR_*. */
static int slot_open(slot *sl, const comm_shm_ref *ref, char *err,
                     size_t errlen)
{
    char path[64], link[128];
    struct stat st;
    ssize_t n;
    size_t len;
    int fd;

    snprintf(path, sizeof path, "/proc/%d/fd/%d", (int)ref->pid,
             (int)ref->fd);
    /* a wrong pid or descriptor must not map some other file */
    n = readlink(path, link, sizeof link - 1);
    if (n < 0) {
        snprintf(err, errlen, "shared memory slot '%s' is gone: %s (did "
                 "the sender exit?)", path, strerror(errno));
        return errno == ENOENT || errno == ESRCH ? COMM_ERR_PEER_DIED
                                                 : COMM_ERR_SYS;
    }
    link[n] = '\0';
    if (strncmp(link, "/memfd:" SLOT_NAME, sizeof "/memfd:" SLOT_NAME - 1)
        != 0) {
        snprintf(err, errlen, "shared memory slot '%s' is '%s' (expected "
                 "a /memfd:" SLOT_NAME " file)", path, link);
        return COMM_ERR_ARG;
    }
    fd = open(path, O_RDWR | O_CLOEXEC);
    if (fd < 0) {
        snprintf(err, errlen, "cannot open shared memory slot '%s': %s",
                 path, strerror(errno));
        return errno == ENOENT ? COMM_ERR_PEER_DIED : COMM_ERR_SYS;
    }
    len = CTL_BYTES + (size_t)ref->cap + 1;
    if (fstat(fd, &st) != 0 || (uint64_t)st.st_size < len) {
        snprintf(err, errlen, "shared memory slot '%s': %lld bytes "
                 "(expected at least %zu)", path,
                 (long long)st.st_size, len);
        close(fd);
        return COMM_ERR_ARG;
    }
    len = (size_t)st.st_size;
    slot_drop(sl);
    sl->map = mmap(NULL, len, PROT_READ | PROT_WRITE,
                   MAP_SHARED | MAP_POPULATE, fd, 0);
    close(fd);
    if (sl->map == MAP_FAILED) {
        sl->map = NULL;
        snprintf(err, errlen, "cannot map shared memory slot '%s' (%zu "
                 "bytes): %s", path, len, strerror(errno));
        return COMM_ERR_SYS;
    }
    sl->maplen = len;
    sl->pid = (int)ref->pid;
    sl->gen = ref->gen;
    sl->cap = ref->cap;
    return 0;
}

int comm_shm_get(comm_shm *s, int peer, const comm_shm_ref *ref,
                 void **data, char *err, size_t errlen)
{
    slot *sl;
    slot_ctl *c;
    int rc;

    comm_shm_release(s);
    if (peer < 0 || peer >= s->npeers || ref->magic != COMM_SHM_MAGIC
        || ref->slot >= COMM_SHM_SLOTS || ref->len > ref->cap
        || ref->cap > SIZE_MAX / 2) {
        snprintf(err, errlen, "bad shared memory reference from peer %d "
                 "(magic 0x%x, slot %u of %d, %llu bytes in %llu)", peer,
                 (unsigned)ref->magic, (unsigned)ref->slot, COMM_SHM_SLOTS,
                 (unsigned long long)ref->len,
                 (unsigned long long)ref->cap);
        return COMM_ERR_ARG;
    }
    sl = s->rx + (size_t)peer * COMM_SHM_SLOTS + ref->slot;
    if (sl->map == NULL || sl->pid != (int)ref->pid || sl->gen != ref->gen) {
        rc = slot_open(sl, ref, err, errlen);
        if (rc)
            return rc;
        s->opened++;
    }
    c = ctl_of(sl);
    if (c->magic != COMM_SHM_MAGIC || c->gen != ref->gen
        || c->cap != ref->cap
        || atomic_load_explicit(&c->busy, memory_order_acquire) != 1) {
        snprintf(err, errlen, "shared memory slot %u of pid %d is not the "
                 "one referenced (file %llu of %llu bytes, busy %u; "
                 "expected file %llu of %llu bytes, busy 1)",
                 (unsigned)ref->slot, (int)ref->pid,
                 (unsigned long long)c->gen, (unsigned long long)c->cap,
                 (unsigned)atomic_load(&c->busy),
                 (unsigned long long)ref->gen,
                 (unsigned long long)ref->cap);
        return COMM_ERR_ARG;
    }
    s->held = c;
    *data = sl->map + CTL_BYTES;
    return 0;
}

void comm_shm_release(comm_shm *s)
{
    if (s->held)
        atomic_store_explicit(&s->held->busy, 0, memory_order_release);
    s->held = NULL;
}

size_t comm_shm_mapped(const comm_shm *s, uint64_t *made,
                       uint64_t *opened)
{
    size_t n = (size_t)s->npeers * COMM_SHM_SLOTS, i, sum = 0;

    for (i = 0; i < n; i++)
        sum += s->tx[i].maplen + s->rx[i].maplen;
    if (made)
        *made = s->made;
    if (opened)
        *opened = s->opened;
    return sum;
}
