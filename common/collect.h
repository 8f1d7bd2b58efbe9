/*
 * collect.h: the two tree/gather patterns around binary-swap, over the
 * communicator table (comm.h):
 *  - the rebroadcast tree PE 0 uses to pass the master's messages on
 *    (a binomial tree: rank r receives from r minus its highest set bit
 *    and forwards to r + 2^k for every 2^k > r);
 *  - the collect phase: every PE zlib-compresses the non-empty part of
 *    its final binary-swap piece (the paper's proposed fix for its slow
 *    collect) and sends it to PE 0, which assembles the whole
 *    intermediate image.
 *
 * Who calls it: common/pe.c (a slave's frame), tests/unit/test_bswap.c.
 * No printing, no exit.
 */
#ifndef COLLECT_H
#define COLLECT_H

#include <stddef.h>
#include <stdint.h>
#include "bswap.h"
#include "comm.h"
#include "msg.h"

/* Parent of rank in the tree rooted at 0 (-1 for rank 0). */
int collect_tree_parent(int rank);

/* Forward a message already held by c->rank to its children in the
 * tree.  Returns 0 or COMM_ERR_*; bytes sent are added to *bytes. */
int collect_tree_forward(comm *c, int tag, const void *buf, size_t len,
                         uint64_t *bytes);

typedef struct collect {
    msg_buf sb;             /* send buffer, owned */
    unsigned char *z;       /* compression scratch, owned */
    size_t zcap;
    float *rows;            /* decompression scratch, owned */
    size_t rowscap;
    uint64_t bytes_sent;    /* last call's bytes */
    char err[400];
} collect;

void collect_init(collect *k);
void collect_free(collect *k);

/* A PE other than 0: send the data rect of img (w wide) to PE 0,
 * compressed if use_zlib; t is copied into the message (its
 * collect_bytes is filled in). */
int collect_send(collect *k, comm *c, int frame, const float *img, int w,
                 const bswap_rect *data, int use_zlib, const msg_timing *t);

/* PE 0: assemble the intermediate image in img (w*h*4 floats), which
 * holds PE 0's own data rect own: clear everything outside own, then
 * receive the pieces of the other c->size-1 PEs and place them.  In
 * place, so no second image is touched or copied.  times[pe] (size
 * c->size, may be NULL) receives every PE's timing (times[0] is left
 * alone).  Returns 0 or COMM_ERR_*. */
int collect_gather(collect *k, comm *c, int frame, float *img,
                   const bswap_rect *own, int w, int h, msg_timing *times);

#endif
