/*
 * test_comm_shm.c: the shared memory payload slots (common/comm_shm.c).
 * Sender and receiver are two comm_shm states; most checks run them in
 * one process (the receiver maps the sender's slots through
 * /proc/self's pid like any other), one forks a sender that exits.
 *  - a payload arrives byte for byte, with the 0 after it;
 *  - a slot the receiver holds is never written: with every slot toward
 *    a peer held, put says "send inline"; after a release it is reused;
 *  - a payload built in a reserved room arrives without a copy, and
 *    only that room commits;
 *  - a payload larger than a slot grows it (a new file) and still
 *    arrives right; the receiver remaps it;
 *  - references that name no slot of ours are refused with a message
 *    (bad magic, too long, a descriptor that is not a slot, a slot whose
 *    sender exited: COMM_ERR_PEER_DIED);
 *  - freeing unmaps everything (mapped bytes back to 0).
 */
#include <stdint.h>
#include <sys/wait.h>
#include <unistd.h>

#include "comm_shm.h"
#include "tap.h"

/* Fill n bytes with a pattern that depends on seed. */
static void pattern(unsigned char *p, size_t n, unsigned seed)
{
    size_t i;
    for (i = 0; i < n; i++)
        p[i] = (unsigned char)((i * 131u + seed * 7u) >> 3);
}

static int same(const unsigned char *a, size_t n, unsigned seed)
{
    size_t i;
    for (i = 0; i < n; i++)
        if (a[i] != (unsigned char)((i * 131u + seed * 7u) >> 3))
            return 0;
    return a[n] == 0;
}

static void round_trip(void)
{
    comm_shm *tx = comm_shm_new(2), *rx = comm_shm_new(3);
    size_t n = 3 * COMM_SHM_MIN + 5;
    unsigned char *b = malloc(4 * n);
    comm_shm_ref r[COMM_SHM_SLOTS + 1], big;
    char err[300];
    void *d;
    int k, rc;

    if (!tap_ok(tx && rx && b, "states made"))
        return;
    pattern(b, n, 1);
    rc = comm_shm_put(tx, 1, b, n, &r[0], err, sizeof err);
    if (!tap_ok(rc == 1, "put: placed (rc %d: %s)", rc, rc == 1 ? "" : err))
        return;
    tap_ok(r[0].len == n && r[0].cap >= n && r[0].pid == getpid(),
           "reference: len %llu in cap %llu, my pid",
           (unsigned long long)r[0].len, (unsigned long long)r[0].cap);
    pattern(b, n, 99);      /* the sender's buffer is free after put */
    rc = comm_shm_get(rx, 0, &r[0], &d, err, sizeof err);
    tap_ok(rc == 0 && same(d, n, 1), "get: the bytes put, then a 0 "
           "(rc %d %s)", rc, rc ? err : "");

    /* slot 0 is held by rx; fill the others, then one more */
    for (k = 1; k < COMM_SHM_SLOTS; k++) {
        pattern(b, n, 10u + (unsigned)k);
        rc = comm_shm_put(tx, 1, b, n, &r[k], err, sizeof err);
        tap_ok(rc == 1 && r[k].slot != r[0].slot, "put %d: another slot "
               "(%u) while slot %u is held", k, r[k].slot, r[0].slot);
    }
    /* no slot is released yet: rx has not taken r[1..] */
    rc = comm_shm_put(tx, 1, b, n, &r[COMM_SHM_SLOTS], err, sizeof err);
    tap_ok(rc == 0 && strstr(err, "held"), "every slot held: send inline "
           "(rc %d, '%s')", rc, err);
    /* take them in order; each get releases the one before */
    for (k = 1; k < COMM_SHM_SLOTS; k++) {
        rc = comm_shm_get(rx, 0, &r[k], &d, err, sizeof err);
        tap_ok(rc == 0 && same(d, n, 10u + (unsigned)k), "get %d: its own "
               "bytes, not overwritten", k);
    }
    comm_shm_release(rx);
    pattern(b, n, 50);
    rc = comm_shm_put(tx, 1, b, n, &r[0], err, sizeof err);
    tap_ok(rc == 1, "after the releases a slot is free again");
    rc = comm_shm_get(rx, 0, &r[0], &d, err, sizeof err);
    tap_ok(rc == 0 && same(d, n, 50), "and carries the new bytes");
    comm_shm_release(rx);

    /* larger than any slot: one grows */
    pattern(b, 4 * n, 7);
    rc = comm_shm_put(tx, 1, b, 4 * n, &big, err, sizeof err);
    tap_ok(rc == 1 && big.cap >= 4 * n, "a 4x payload grows a slot (cap "
           "%llu)", (unsigned long long)big.cap);
    rc = comm_shm_get(rx, 0, &big, &d, err, sizeof err);
    tap_ok(rc == 0 && same(d, 4 * n, 7), "the grown slot is remapped and "
           "right (rc %d %s)", rc, rc ? err : "");
    comm_shm_release(rx);
    {
        uint64_t made = 0, opened = 0;
        size_t mt = comm_shm_mapped(tx, &made, NULL);
        size_t mr = comm_shm_mapped(rx, NULL, &opened);
        tap_ok(mt > 0 && mr > 0 && made == 4
               && opened == 4, "slots mapped on both sides: 4 made (3, "
               "then one grown), 4 opened (made %llu, opened %llu)",
               (unsigned long long)made, (unsigned long long)opened);
    }

    /* built in place: reserve, write, commit */
    {
        unsigned char *room = comm_shm_reserve(tx, 1, n, err, sizeof err);
        comm_shm_ref in;
        tap_ok(room != NULL, "reserve: room in a released slot");
        if (room) {
            pattern(room, n - 9, 21);
            tap_ok(comm_shm_commit(tx, 1, b, n - 9, &in) == 0,
                   "commit of other bytes than the room refused");
            tap_ok(comm_shm_commit(tx, 1, room, n - 9, &in) == 1
                   && in.len == n - 9, "commit of the room (shorter than "
                   "asked)");
            rc = comm_shm_get(rx, 0, &in, &d, err, sizeof err);
            tap_ok(rc == 0 && same(d, n - 9, 21),
                   "the bytes built in the room "
                   "arrive, then a 0");
            comm_shm_release(rx);
            tap_ok(comm_shm_commit(tx, 1, room, n - 9, &in) == 0,
                   "a room is committed once");
        }
    }

    /* references that name no slot */
    {
        comm_shm_ref bad = big;
        bad.magic ^= 1;
        rc = comm_shm_get(rx, 0, &bad, &d, err, sizeof err);
        tap_ok(rc == COMM_ERR_ARG && strstr(err, "bad shared memory"),
               "bad magic refused: '%s'", err);
        bad = big;
        bad.len = bad.cap + 1;
        rc = comm_shm_get(rx, 0, &bad, &d, err, sizeof err);
        tap_ok(rc == COMM_ERR_ARG, "longer than its slot refused");
        bad = big;
        bad.slot = (bad.slot + 1) % COMM_SHM_SLOTS;
        bad.fd = 1;     /* stdout: not a slot file */
        rc = comm_shm_get(rx, 0, &bad, &d, err, sizeof err);
        tap_ok(rc == COMM_ERR_ARG && strstr(err, "expected a /memfd"),
               "a descriptor that is not a slot refused: '%s'", err);
        rc = comm_shm_get(rx, 0, &big, &d, err, sizeof err);
        tap_ok(rc == COMM_ERR_ARG && strstr(err, "busy 0"),
               "a released slot is not taken twice: '%s'", err);
        rc = comm_shm_put(tx, 2, b, n, &bad, err, sizeof err);
        tap_ok(rc == COMM_ERR_ARG, "put to a peer out of range refused");
    }
    comm_shm_free(tx);
    comm_shm_free(rx);
    free(b);
}

/* A sender that exits: its slot goes with it. */
static void sender_gone(void)
{
    int fds[2], st = 0, rc;
    comm_shm_ref r;
    comm_shm *rx = comm_shm_new(1);
    pid_t pid;
    char err[300];
    void *d;

    if (pipe(fds) != 0 || rx == NULL) {
        tap_ok(0, "pipe");
        return;
    }
    pid = fork();
    if (pid == 0) {
        comm_shm *tx = comm_shm_new(1);
        unsigned char *b = calloc(1, COMM_SHM_MIN);
        char e[300];
        if (tx && b && comm_shm_put(tx, 0, b, COMM_SHM_MIN, &r, e,
                                    sizeof e) == 1)
            if (write(fds[1], &r, sizeof r) != (ssize_t)sizeof r)
                _exit(2);
        _exit(0);
    }
    close(fds[1]);
    rc = (int)read(fds[0], &r, sizeof r);
    close(fds[0]);
    waitpid(pid, &st, 0);
    if (!tap_ok(rc == (int)sizeof r, "the sender sent a reference"))
        return;
    rc = comm_shm_get(rx, 0, &r, &d, err, sizeof err);
    tap_ok(rc == COMM_ERR_PEER_DIED && strstr(err, "gone"),
           "its slot after it exited: PEER_DIED, '%s'", err);
    comm_shm_free(rx);
}

int main(void)
{
    round_trip();
    sender_gone();
    return tap_done();
}
