/*
 * slave.h: internals of bin/slave, one PE of the parallel renderer.
 *
 *   slave.c   main: enroll, INIT from the master, the event loop (PE 0
 *             waits on the doorbell, the others on their tree parent),
 *             error reports to the master
 *   bell.c    the socket doorbell PE 0 listens on
 *
 * What a PE does with each message (rebroadcast down the tree, brick,
 * render, binary-swap, collect, warp) is common/pe.c, transport-neutral
 * and unit-tested over threads; this program is only its PVM event
 * loop.
 */
#ifndef SLAVE_H
#define SLAVE_H

#include <stddef.h>
#include <stdint.h>

#include "comm.h"
#include "msg.h"
#include "pe.h"

typedef struct slave {
    comm *c;                /* owned (commpvm_comm_new) */
    msg_init init;          /* from the master */
    pe pe;                  /* my brick and frame state (common/pe.h) */
    int remote;             /* on another host than the master */
    char host[256];         /* my host's name in the virtual machine */
} slave;

/* slave.c: report an error to the master (MSG_TAG_ERROR, also on
 * stderr) and exit(1). */
void slave_fail(slave *s, const char *fmt, ...)
    __attribute__((format(printf, 2, 3), noreturn));

/* bell.c */
/* Listen on a loopback (or any, if remote) TCP port; 0 or -1 (err). */
int bell_listen(int *fd, int *port, int any_interface, char *err,
                size_t errlen);
#define BELL_PENDING_MAX 256    /* connections awaiting a cookie at once */
#define BELL_COOKIE_MS 1000     /* time each has to send its cookie */
/* Accept the master's connection carrying the cookie, within
 * timeout_ms; all connections are served at once and each without the
 * right cookie after BELL_COOKIE_MS is dropped.  Returns the connected
 * fd or -1 with err. */
int bell_accept(int lfd, const unsigned char *cookie, int timeout_ms,
                char *err, size_t errlen);
/* Block (no polling) until the bell rings; returns the number of rings
 * (>= 1), 0 on EOF (the master is gone), -1 on error. */
int bell_wait(int fd);

#endif
