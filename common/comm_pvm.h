/*
 * comm_pvm.h: the PVM 3 transport of the communicator table (comm.h) and
 * the task management around it: joining the virtual machine, spawning,
 * exit notifications, hosts.  comm_pvm.c is the only file that includes
 * pvm3.h; only bin/master and bin/slave link it (libcommpvm.a), so
 * everything that runs over comm.h alone (binary-swap, collect, one PE's
 * frame) stays testable without a pvmd.
 *
 * Errors: functions return 0 or a negative COMM_ERR_* with a message in
 * err (or c->err).  Nothing here prints or exits.
 */
#ifndef COMM_PVM_H
#define COMM_PVM_H

#include <stddef.h>
#include <stdint.h>

#include "comm.h"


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
 * from now on.  The caller owns (and frees) what it gets back.  A
 * payload that arrived in shared memory is copied out first (its slot
 * goes back to the sender).  0, or COMM_ERR_NOMEM (nothing swapped). */
int commpvm_buf_swap(comm *c, void **buf, size_t *cap);
/* Where the last receive's payload lies (in c's buffer or in a slot):
 * pointers into it keep their offset from here after commpvm_buf_swap,
 * in the buffer the caller got back. */
const void *commpvm_last_payload(const comm *c);
/* Big payloads (COMM_SHM_MIN bytes and more) to tasks on my host
 * through shared memory (common/comm_shm.h) when on, else inline in the
 * PVM message; receiving either kind needs it on.  Call after
 * commpvm_comm_new, on the master and every PE alike.  0 or
 * COMM_ERR_NOMEM. */
int commpvm_shm_set(comm *c, int on);
/* What went through shared memory since commpvm_shm_set. */
typedef struct commpvm_shm_stats {
    uint64_t shm_msgs;          /* payloads sent through a slot */
    uint64_t shm_bytes;
    uint64_t inline_msgs;       /* big local payloads sent inline because
                                   every slot toward the peer was held */
    uint64_t slots_made;        /* slot files made (and grown) */
    uint64_t slots_opened;      /* peers' slot files mapped */
    size_t mapped_bytes;        /* shared memory mapped now */
} commpvm_shm_stats;
void commpvm_shm_stats_get(const comm *c, commpvm_shm_stats *st);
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
