/*
 * comm_shm.h: big payloads between processes of one host through shared
 * memory, for a message transport (comm_pvm.c) that then carries only a
 * small reference (comm_shm_ref) instead of the bytes.
 *
 * Each sender keeps, for every peer it sends big payloads to, up to
 * COMM_SHM_SLOTS slots.  A slot is an anonymous shared memory file
 * (memfd_create: it has no name anywhere, so nothing can be left behind
 * when a process dies; the kernel frees it with its last mapping) with a
 * control word and room for one payload.  The receiver maps the slot
 * the reference names through the sender's /proc/PID/fd/FD once, reads
 * the payload where it lies (no copy) and releases the slot when it is
 * done with it (the transport's next receive), by clearing the control
 * word.  The sender writes only into a slot it sees released: when all
 * of a peer's slots are still held, comm_shm_put says so and the caller
 * sends that payload inline, so a send never waits for the receiver.
 * A slot grows (a new file) only while it is free; it is sized with
 * headroom and its pages are populated once, because every first touch
 * of a fresh page costs about 20 us on these machines
 * (common/pvm-notes.md §3.2).
 *
 * Who calls it: common/comm_pvm.c, tests/unit/test_comm_shm.c.  Linux
 * only.  Errors: functions return 0 / 1 or a negative COMM_ERR_* with a
 * message in err.  Nothing here prints or exits.
 */
#ifndef COMM_SHM_H
#define COMM_SHM_H

#include <stddef.h>
#include <stdint.h>

#include "comm.h"

#define COMM_SHM_MIN 65536      /* bytes: smaller payloads go inline */
#define COMM_SHM_SLOTS 3        /* slots per (sender, receiver) pair */
#define COMM_SHM_MAGIC 0x70767253u  /* "Srvp": a comm_shm_ref */

/* What the transport's message carries instead of the payload. */
typedef struct comm_shm_ref {
    uint32_t magic;             /* COMM_SHM_MAGIC */
    int32_t pid;                /* the sender's process id */
    int32_t fd;                 /* the slot's descriptor in the sender */
    uint32_t slot;              /* 0..COMM_SHM_SLOTS-1 */
    uint64_t gen;               /* the slot file's number, unique in the
                                   sender: a new file, a new number */
    uint64_t cap;               /* the slot's payload capacity, bytes */
    uint64_t len;               /* the payload's length, bytes <= cap */
} comm_shm_ref;

typedef struct comm_shm comm_shm;

/* State of one process: its slots toward npeers peers and its mappings
 * of theirs (peers are numbered 0..npeers-1 by the caller).  NULL on no
 * memory. */
comm_shm *comm_shm_new(int npeers);
void comm_shm_free(comm_shm *s);        /* NULL-safe; unmaps, closes */

/* Sender: copy len bytes (followed by a 0 byte, as the transport's
 * inline receive adds) into a released slot toward peer and describe
 * it in *ref.  Returns 1 when placed, 0 when every slot toward peer is
 * still held or no shared memory can be had (the reason in err): send
 * inline then.  COMM_ERR_ARG for a bad peer. */
int comm_shm_put(comm_shm *s, int peer, const void *buf, size_t len,
                 comm_shm_ref *ref, char *err, size_t errlen);

/* Sender, without a copy: room for len bytes in a released slot
 * toward peer, to build the payload in; NULL when every slot is held or
 * none can be had (the reason in err).  Valid until the next reserve or
 * put. */
void *comm_shm_reserve(comm_shm *s, int peer, size_t len, char *err,
                       size_t errlen);
/* Sender: hand the len bytes built at data, which must be the room the
 * last comm_shm_reserve gave for peer (len at most what it asked for),
 * to the receiver: fills *ref, returns 1; 0 when data is not that
 * room. */
int comm_shm_commit(comm_shm *s, int peer, const void *data, size_t len,
                    comm_shm_ref *ref);

/* Receiver: the payload *ref (received from peer) names, mapped on
 * first use; *data is valid and the slot held until comm_shm_release.
 * A previous payload still held is released first.  Returns 0,
 * COMM_ERR_PEER_DIED when the sender's slot is gone (it exited), or
 * COMM_ERR_ARG / COMM_ERR_SYS with err naming the reference. */
int comm_shm_get(comm_shm *s, int peer, const comm_shm_ref *ref,
                 void **data, char *err, size_t errlen);

/* Receiver: release the slot the last comm_shm_get returned, if still
 * held, so that its sender may write into it again. */
void comm_shm_release(comm_shm *s);

/* Bytes of shared memory this process has mapped (its own slots and its
 * peers'), for diagnostics and tests; *made (may be NULL) receives how
 * many slot files it made, *opened how many of its peers' it mapped. */
size_t comm_shm_mapped(const comm_shm *s, uint64_t *made,
                       uint64_t *opened);

#endif
