/*
 * pe.h: one PE of the parallel renderer, transport-neutral: its brick of
 * the volume and its part of every frame.  A PE reads only its own k-d
 * brick plus a ghost border from the volume file, renders it with the
 * shear-warp library into the intermediate image shared by all bricks of
 * the view (Lacroute & Levoy 1994), binary-swap composites in visibility
 * order (Ma et al. 1994), and the pieces are collected at PE 0, which
 * warps the assembled intermediate image once and sends the final image
 * to the master.  Compositing in the shared sheared space and warping
 * once is what makes the result independent of P up to float rounding.
 *
 * Everything goes through the communicator table (comm.h), so the same
 * code runs as bin/slave over PVM and as threads over comm_loop in
 * tests/unit/test_pe.c.  The caller owns the event loop: it receives a
 * message (PE 0 from the master, the others from their tree parent,
 * collect_tree_parent) and hands it to pe_handle.  PE 0 may already
 * hold the master's next message, taken during the frame before (see
 * pe_ahead): then the loop hands that to pe_handle_ahead instead.
 *
 * Who calls it: slave/slave.c, tests/unit/test_pe.c, test_bswap.c.
 * Library code: returns errors (message in p->err), never prints or
 * exits.
 */
#ifndef PE_H
#define PE_H

#include <stddef.h>
#include <stdint.h>

#include "bswap.h"
#include "collect.h"
#include "comm.h"
#include "msg.h"
#include "vp.h"

enum {
    PE_OK = 0,
    PE_QUIT = 1,            /* pe_handle: the master said quit */
    PE_ERR_NOMEM = -1,      /* allocation failed */
    PE_ERR_MSG = -2,        /* a message is malformed or out of order */
    PE_ERR_VOLUME = -3,     /* the brick cannot be read or set */
    PE_ERR_RENDER = -4,     /* the renderer refused (parameters, view) */
    PE_ERR_COMM = -5        /* the transport failed (binary-swap, ...) */
};

/* How this PE runs (from the master's INIT message and where it runs). */
typedef struct pe_opts {
    int zlib;               /* compress my collect piece */
    int delay_ms;           /* test hook: sleep this long before render */
    int remote;             /* on another host than the master */
    char host[256];         /* my host's name, for errors when remote */
} pe_opts;

/* State of one PE; reused across frames (buffers grow only). */
typedef struct pe {
    comm *c;                /* borrowed: rank, size, the transport */
    pe_opts o;              /* copied */
    msg_volume *vol;        /* owned, NULL until the first volume */
    vp_context *ctx;        /* owned */
    void *voxels;           /* owned: my brick plus ghost border */
    vp_params p;            /* current parameters */
    float *img;             /* owned: my intermediate image copy; at
                             * PE 0 the assembled one after collect */
    size_t img_cap;         /* floats */
    size_t img_most;        /* pixels: the largest intermediate frame of
                               any view at this scale (vp_interm.max_px),
                               what img reserves when it grows */
    float *final;           /* owned, PE 0: warped image, when the
                             * master asks for floats (8-bit frames are
                             * warped a band at a time into final8) */
    size_t final_cap;
    unsigned char *final8;  /* owned, PE 0: it in 8 bits (MSG_FR_RGB8,
                             * MSG_FR_RGBA8), what the master writes */
    size_t final8_cap;
    bswap bs;
    collect col;
    msg_buf sb;             /* image message, PE 0 */
    msg_timing times[MSG_MAX_PES];  /* this frame's, per PE (PE 0) */
    size_t own_lo[MSG_MAX_PES][3];  /* the box each PE composites: its
                                       brick of the volume message until a
                                       frame moves the cuts (MSG_FR_OWN) */
    size_t own_hi[MSG_MAX_PES][3];
    bswap_rect region;      /* last pe_composite: the region I own */
    uint64_t bcast_bytes;   /* rebroadcast bytes of the last message */
    /* PE 0: the master's next message, taken and passed down the tree
     * during a frame (pe_ahead), acted on after it */
    int ahead;              /* 1: ahead_* hold such a message */
    int ahead_tag;
    unsigned char *ahead_buf;   /* owned */
    size_t ahead_len, ahead_cap;
    uint64_t ahead_bytes;   /* its rebroadcast bytes */
    unsigned char *cur_buf; /* owned: the ahead message being acted on */
    size_t cur_cap;
    double t_free;          /* clk_real_s() when my last frame ended, 0 */
    double serial_ms;       /* PE 0: thread CPU ms of its last image's
                               warp, conversion, pack and send, 0 */
    char err[1400];         /* message of the last error */
} pe;

/* Set up p for the endpoint c (borrowed, must outlive p).  Returns 0 or
 * PE_ERR_NOMEM; p can be freed either way. */
int pe_init(pe *p, comm *c, const pe_opts *o);
void pe_free(pe *p);                            /* NULL-safe */

/* Pass a message from the master on down the rebroadcast tree, then act
 * on it: VOLUME (pe_volume), FRAME (pe_frame), QUIT.  Returns 0,
 * PE_QUIT, or a negative PE_ERR_* with the message in p->err. */
int pe_handle(pe *p, int tag, const void *buf, size_t len);

/* PE 0 with other PEs looks for the master's next message during a
 * frame, once it has every PE's piece, and passes it down the tree at
 * once, so that the others start on it while PE 0 still warps and sends
 * the image: otherwise they would wait for that too (the master sends
 * frame N+1 before image N is back).  Not earlier: taken right after
 * PE 0's render, a PE's (empty) piece of frame N+1 reached PE 0's
 * gather of frame N in 2 of about 20 runs of t2001/t2010 under load,
 * over PVM only (cause not pinned down); once PE 0 holds every piece of
 * frame N nothing of N+1 can be taken for it.  Returns
 * 1 if p holds such a message: the event loop then calls
 * pe_handle_ahead for it instead of receiving one from the master (the
 * doorbell has rung for it as for any other). */
int pe_ahead(const pe *p);

/* Act on the message pe_ahead says is held (it has been passed on
 * already); returns as pe_handle does. */
int pe_handle_ahead(pe *p);

/* A volume message (payload of MSG_TAG_VOLUME): read my brick and its
 * ghost border.  0 or a negative PE_ERR_*. */
int pe_volume(pe *p, const void *buf, size_t len);

/* A frame message: render my brick, composite, collect; PE 0 also warps
 * and sends the image (MSG_TAG_IMAGE) to COMM_MASTER.  0 or a negative
 * PE_ERR_*. */
int pe_frame(pe *p, const void *buf, size_t len);

/* Make p->img hold a w x h RGBA float image (contents undefined), with
 * room for p->img_most pixels when it grows.  0 or PE_ERR_NOMEM. */
int pe_image_reserve(pe *p, int w, int h);

/* Composite p->img (w x h, *bbox its non-empty rectangle) with the other
 * PEs' by binary-swap in visibility order (order[k] = rank at position k,
 * the same on every PE), then collect: PE 0 assembles the intermediate
 * image in p->img, the others send their piece with p->times[rank].
 * Sets p->region, and the composite/collect fields of p->times[rank].
 * 0 or PE_ERR_COMM / PE_ERR_NOMEM. */
int pe_composite(pe *p, int frame, const int *order, int w, int h,
                 bswap_rect *bbox);

#endif
