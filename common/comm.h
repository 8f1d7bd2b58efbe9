/*
 * comm.h: the communicator table the parallel pipeline talks through.
 *
 * A comm is a small table of functions (send, receive) plus the caller's
 * rank and the number of slaves, in the spirit of IceT's communicator:
 * binary-swap (bswap.c), collect and the rebroadcast tree (collect.c)
 * and one PE's frame (pe.c) only see this header, so they run unchanged
 * over PVM (comm_pvm.c, the only file that includes pvm3.h; its task
 * management is in comm_pvm.h) and over threads in one process
 * (comm_loop.c, for unit tests).
 *
 * Ranks 0..size-1 are the slaves (PEs); COMM_MASTER names the master.
 * Messages are byte strings with an integer tag; between one sender and
 * one receiver they arrive in the order sent.
 *
 * Errors: functions return 0 or a negative COMM_ERR_* and keep a message
 * in c->err.  Nothing here prints or exits.
 */
#ifndef COMM_H
#define COMM_H

#include <stddef.h>
#include <stdint.h>

enum {
    COMM_OK = 0,
    COMM_ERR_NOMEM = -1,        /* allocation failed */
    COMM_ERR_ARG = -2,          /* bad rank, tag or length */
    COMM_ERR_SYS = -3,          /* the transport failed (pvmd gone, ...) */
    COMM_ERR_PEER_DIED = -4,    /* a task we depend on exited */
    COMM_ERR_TIMEOUT = -5       /* nothing arrived in time */
};

#define COMM_ANY (-1)           /* receive from any source */
#define COMM_MASTER (-2)        /* the master process (not a PE) */
#define COMM_TAG_MAX 100000     /* tags are 1..COMM_TAG_MAX */

typedef struct comm comm;

/* One communicator endpoint.  The function pointers are the transport;
 * impl is its private state (owned by the transport). */
struct comm {
    int rank;                   /* 0..size-1, or COMM_MASTER */
    int size;                   /* number of slaves (PEs), >= 1 */
    /* Send len bytes to dest (a rank or COMM_MASTER) with a tag.  buf is
     * borrowed only for the duration of the call. */
    int (*send)(comm *c, int dest, int tag, const void *buf, size_t len);
    /* Receive the next message from src (rank, COMM_MASTER or COMM_ANY)
     * with the tag (COMM_ANY: any tag).  *buf points into storage OWNED
     * by the comm, valid until the next recv on this comm.  *from and
     * *got_tag may be NULL.  timeout_ms < 0 blocks (the transport still
     * returns COMM_ERR_PEER_DIED if a task it watches exits). */
    int (*recv)(comm *c, int src, int tag, int timeout_ms, void **buf,
                size_t *len, int *from, int *got_tag);
    /* Optional (NULL: none): room for len bytes in which the caller
     * may build its next message to dest, so that a send of exactly
     * that room (at most len bytes) to dest moves no bytes (a shared
     * memory slot, comm_pvm.c; the queued copy, comm_loop.c).  Returns
     * NULL when the transport has none for it: build the message in
     * your own buffer then.  Valid until the next send on c. */
    void *(*send_space)(comm *c, int dest, size_t len);
    void *impl;                 /* transport state, owned */
    uint64_t bytes_sent;        /* running total, for the timing tables */
    char err[256];              /* message of the last error */
};

/* Convenience wrappers that also count bytes. */
int comm_send(comm *c, int dest, int tag, const void *buf, size_t len);
int comm_recv(comm *c, int src, int tag, void **buf, size_t *len,
              int *from);
/* c->send_space, or NULL when the transport has none. */
void *comm_send_space(comm *c, int dest, size_t len);
int comm_recv_timed(comm *c, int src, int tag, int timeout_ms, void **buf,
                    size_t *len, int *from, int *got_tag);

/* ---- comm_loop.c: P ranks as threads of one process ---- */
typedef struct comm_loop comm_loop;

/* Create mailboxes for size ranks plus the master.  NULL on no memory. */
comm_loop *comm_loop_new(int size);
void comm_loop_free(comm_loop *lp);             /* NULL-safe */
/* The endpoint of rank (0..size-1 or COMM_MASTER); owned by lp. */
comm *comm_loop_get(comm_loop *lp, int rank);
/* Run fn(comm, arg_i) for every rank 0..size-1 in its own thread and
 * wait for all; args[i] is passed to rank i (args may be NULL).  When an
 * fn returns non-zero, every receive that finds no message from then on
 * returns COMM_ERR_PEER_DIED (as a PVM task exit would), so the other
 * ranks end too.  Returns 0 if every fn returned 0, else the first
 * non-zero result. */
int comm_loop_run(comm_loop *lp, int (*fn)(comm *c, void *arg),
                  void **args);

#endif
