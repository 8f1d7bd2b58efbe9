/*
 * comm.h: the communicator table the parallel pipeline talks through.
 *
 * A comm is a small table of functions (send, receive) plus the caller's
 * rank and the number of slaves, in the spirit of IceT's communicator:
 * binary-swap (bswap.c), collect and the rebroadcast tree (collect.c)
 * only see this header, so they run unchanged over PVM (comm_pvm.c, the
 * only file that includes pvm3.h) and over threads in one process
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
    void *impl;                 /* transport state, owned */
    uint64_t bytes_sent;        /* running total, for the timing tables */
    char err[256];              /* message of the last error */
};

/* Convenience wrappers that also count bytes. */
int comm_send(comm *c, int dest, int tag, const void *buf, size_t len);
int comm_recv(comm *c, int src, int tag, void **buf, size_t *len,
              int *from);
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

/* ---- comm_pvm.c: PVM 3 transport and task management ----
 * Only bin/master and bin/slave link these (libcommpvm.a). */

/* Information about this task after commpvm_enroll. */
typedef struct commpvm_self {
    int tid;                    /* my task id */
    int parent;                 /* parent tid (> 0 for a slave) */
    int is_slave;               /* 1 iff parent > 0 */
    int started_pvmd;           /* 1 if commpvm_enroll started the pvmd */
} commpvm_self;

/* Join the virtual machine; if no pvmd runs and start_pvmd is set,
 * start a private one on localhost first.  Ignores SIGTERM-on-halt
 * concerns for the caller (see commpvm_halt).  Returns 0 or COMM_ERR_*,
 * with the message in err. */
int commpvm_enroll(commpvm_self *self, int start_pvmd, char *err,
                   size_t errlen);

/* Name of a PVM error code ("PvmNoFile"), "PvmOk" for 0. */
const char *commpvm_strerror(int code);

/* Route and fragment options: direct task-to-task TCP when direct != 0;
 * PvmFragSize frag bytes (0: keep PVM's default of 4080).  Large
 * payloads are packed in place (one fragment whatever the size), so the
 * fragment size matters for the small messages only.  Returns 0 or
 * COMM_ERR_SYS. */
int commpvm_route_set(int direct, int frag, char *err, size_t errlen);

/* Send the output of spawned tasks to stream (stderr); show_tids adds
 * task-id prefixes and PVM's [tNNNN] BEGIN / EOF lines.  NULL stops
 * catching. */
void commpvm_catchout(void *stream, int show_tids);

/* Spawn n copies of the absolute path prog with argv (NULL-terminated,
 * may be NULL) on this host; tids[] receives the task ids.  Returns the
 * number started (n on success) or a negative COMM_ERR_*; err names the
 * program and the PVM error. */
int commpvm_spawn(const char *prog, char **argv, int n, int *tids,
                  char *err, size_t errlen);

/* Ask for a PvmTaskExit notification (tag MSG_TAG_EXIT) for each tid. */
int commpvm_notify_exit(const int *tids, int n, int tag);

/* Kill one task (SIGTERM through its pvmd). */
void commpvm_kill(int tid);

/* Leave the VM (stops catching output first so it cannot block). */
void commpvm_exit(void);

/* Halt the whole VM (ignores SIGTERM in the caller first). */
void commpvm_halt(void);

/* Build a communicator over PVM.  tids[0..size-1] are the PEs' task ids,
 * master the master's tid; rank is mine (COMM_MASTER for the master).
 * exit_tag is the tag PvmTaskExit notifications arrive with: a receive
 * that sees one for a watched tid returns COMM_ERR_PEER_DIED and stores
 * the dead tid (commpvm_dead_tid).  Returns NULL on no memory. */
comm *commpvm_comm_new(int rank, int size, const int *tids, int master,
                       int exit_tag);
void commpvm_comm_free(comm *c);                /* NULL-safe */
/* tid that exited, as seen by the last COMM_ERR_PEER_DIED, else 0. */
int commpvm_dead_tid(const comm *c);
/* Take over the buffer the last receive on c returned: swap it with the
 * caller's *buf (capacity *cap, may be NULL/0), which c receives into
 * from now on.  The caller owns (and frees) what it gets back. */
void commpvm_buf_swap(comm *c, void **buf, size_t *cap);
/* Rank (0..size-1) of a tid, COMM_MASTER for the master, or COMM_ANY. */
int commpvm_rank_of(const comm *c, int tid);
/* 1 if two tasks run on the same host (pvm_tidtohost), else 0. */
int commpvm_same_host(int tid_a, int tid_b);
/* Process id of a task (from pvm_tasks), or -1. */
int commpvm_pid_of(int tid);

/* ---- several hosts (master --host/--hosts) ---- */

/* PVM error codes callers tell apart (the values of pvm3.h, checked in
 * comm_pvm.c), so code outside comm_pvm.c need not include pvm3.h. */
enum {
    COMMPVM_ERR_BADPARAM = -2,      /* PvmBadParam */
    COMMPVM_ERR_NOHOST = -6,        /* PvmNoHost */
    COMMPVM_ERR_NOFILE = -7,        /* PvmNoFile */
    COMMPVM_ERR_DUPHOST = -28,      /* PvmDupHost */
    COMMPVM_ERR_CANTSTART = -29,    /* PvmCantStart */
    COMMPVM_ERR_IPLOOPBACK = -36    /* PvmIPLoopback */
};

/* 1 if a pvmd address file exists for this user ($PVM_TMP, PVM_VMID),
 * i.e. commpvm_enroll would join a running pvmd, else 0. */
int commpvm_pvmd_running(void);

/* Like commpvm_enroll, but a pvmd started here runs under the host name
 * pvmd_name (NULL or "": "localhost").  A virtual machine that spans
 * hosts needs a name that resolves to a non-loopback address here:
 * pvmd refuses pvm_addhosts with PvmIPLoopback otherwise. */
int commpvm_enroll_as(commpvm_self *self, int start_pvmd,
                      const char *pvmd_name, char *err, size_t errlen);

/* Add hosts to the virtual machine (pvm_addhosts).  specs[i] is a host
 * name optionally followed by PVM hostfile options ("nodeb ep=/opt/bin
 * wd=/tmp").  codes[i] receives 0 (added), PvmDupHost (already in the
 * machine) or another PVM error code (name it with commpvm_strerror).
 * Returns 0, or COMM_ERR_SYS with err when the call itself failed. */
int commpvm_add_hosts(char **names, int n, int *codes, char *err,
                      size_t errlen);
/* Remove hosts (by the names they were added under); errors ignored. */
void commpvm_del_hosts(char **names, int n);

/* One host of the virtual machine (pvm_config). */
typedef struct commpvm_host {
    int dtid;                   /* its pvmd's tid */
    char name[256];             /* the name it was added under */
    char arch[32];
} commpvm_host;
/* Fill up to max hosts; returns the number of hosts in the machine (may
 * exceed max) or COMM_ERR_SYS with err. */
int commpvm_config(commpvm_host *hosts, int max, char *err, size_t errlen);
/* The name of the host a task runs on, as the machine knows it; 0, or
 * -1 (name set to "?"). */
int commpvm_host_of(int tid, char *name, size_t len);

/* Spawn n copies of prog on one host (PvmTaskHost; host "." is the
 * caller's).  prog is an absolute path, or a bare name that the host's
 * pvmd looks up in its ep= path.  Same results as commpvm_spawn; err
 * names the program, the host and the PVM error. */
int commpvm_spawn_on(const char *prog, char **argv, const char *host,
                     int n, int *tids, char *err, size_t errlen);

#endif
