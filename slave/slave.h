/*
 * slave.h: internals of bin/slave, one PE of the parallel renderer.
 *
 *   slave.c   main: enroll, INIT from the master, the event loop (PE 0
 *             waits on the doorbell, the others on their tree parent),
 *             rebroadcast through the tree, error reports to the master
 *   bell.c    the socket doorbell PE 0 listens on
 *   render.c  brick loading, rendering (volpack), binary-swap, collect,
 *             warp at PE 0 and the image message to the master
 */
#ifndef SLAVE_H
#define SLAVE_H

#include <stddef.h>
#include <stdint.h>

#include "bswap.h"
#include "collect.h"
#include "comm.h"
#include "msg.h"
#include "vp.h"

typedef struct slave {
    comm *c;                /* owned (commpvm_comm_new) */
    msg_init init;          /* from the master */
    msg_volume *vol;        /* owned, NULL until the first volume */
    vp_context *ctx;        /* owned */
    void *voxels;           /* owned: my brick plus ghost border */
    vp_params p;            /* current parameters */
    float *img;             /* owned: my intermediate image copy */
    size_t img_cap;         /* floats */
    float *full;            /* owned, PE 0: assembled intermediate */
    size_t full_cap;
    float *final;           /* owned, PE 0: warped image */
    size_t final_cap;
    bswap bs;
    collect col;
    msg_buf sb;             /* image message, PE 0 */
    msg_timing times[MSG_MAX_PES];
    uint64_t bcast_bytes;   /* rebroadcast bytes of this frame */
    int remote;             /* on another host than the master */
    int zlib;               /* compress my collect piece (another host
                               than PE 0's, or --zlib) */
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

/* render.c */
void render_init(slave *s);
void render_free(slave *s);
/* Handle a volume message (payload of MSG_TAG_VOLUME): read my brick. */
void render_volume(slave *s, const void *buf, size_t len);
/* Handle a frame message: render, composite, collect (PE 0: warp and
 * send the image to the master). */
void render_frame(slave *s, const void *buf, size_t len);

#endif
