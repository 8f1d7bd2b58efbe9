/*
 * bswap.h: binary-swap compositing (Ma, Painter, Hansen, Krogh, "Parallel
 * Volume Rendering Using Binary-Swap Compositing", IEEE CG&A 1994) for
 * any number of PEs, over the communicator table (comm.h).
 *
 * Every PE holds a full-size premultiplied RGBA float image (here: its
 * brick's part of the shared sheared intermediate image) and the
 * bounding rectangle of its non-empty pixels.  The PEs are ranked in
 * visibility order (front first).  When P is not a power of two, the
 * first 2*(P - P2) PEs in that order (P2 = largest power of two <= P)
 * are paired and the back one of each pair folds its image into the
 * front one, so P2 PEs remain, still contiguous in depth.  Then log2(P2)
 * rounds: in round r a PE exchanges half of its current region (split
 * across the longer side) with the PE whose position differs in bit r,
 * sending only the non-empty rectangle of the half it gives away, and
 * composites what it receives in front of or behind its own pixels.
 * Each PE ends owning one region of 1/P2 of the image.
 *
 * Who calls it: common/pe.c (a slave's frame), tests/unit/test_bswap.c.
 * No printing, no exit.
 */
#ifndef BSWAP_H
#define BSWAP_H

#include <stddef.h>
#include <stdint.h>
#include "comm.h"
#include "msg.h"

typedef struct bswap_rect {
    int x0, y0, x1, y1;     /* [x0,x1) x [y0,y1); empty if x0>=x1||y0>=y1 */
} bswap_rect;

int bswap_rect_empty(const bswap_rect *r);
/* Intersection and bounding union (an empty operand is ignored). */
bswap_rect bswap_rect_and(const bswap_rect *a, const bswap_rect *b);
bswap_rect bswap_rect_or(const bswap_rect *a, const bswap_rect *b);

/* Premultiplied "over" on a rectangle of two w-wide RGBA float images:
 * dst = src over dst when src_front, else dst = dst over src.  src rows
 * are src_stride floats apart and start at the rectangle's corner. */
void bswap_over(float *dst, int w, const bswap_rect *r, const float *src,
                size_t src_stride, int src_front);

/* Working state of one PE; reuse across frames (buffers grow only). */
typedef struct bswap {
    int tag_fold;           /* tag for the fold step */
    int tag_swap;           /* round r uses tag_swap + r */
    msg_buf sb;             /* send buffer, owned */
    uint64_t bytes_sent;    /* last run's bytes sent */
    int rounds;             /* last run's swap rounds */
    char err[400];
} bswap;

void bswap_init(bswap *b, int tag_fold, int tag_swap);
void bswap_free(bswap *b);

/* Composite.  img: w*h*4 floats (borrowed, modified in place); *bbox: on
 * input the non-empty rectangle of img, on output the non-empty part of
 * the final region; *region: on output the region this PE owns (empty
 * for a PE folded out).  order[k] is the rank at visibility position k
 * (k = 0 frontmost), the same array on every PE.  Returns 0 or a
 * COMM_ERR_* code with the message in b->err. */
int bswap_run(bswap *b, comm *c, const int *order, float *img, int w,
              int h, bswap_rect *bbox, bswap_rect *region);

/* The region owned after the swap by the PE at visibility position pos
 * of P (for collectors that want to know the layout), empty if folded. */
bswap_rect bswap_region_of(int pos, int P, int w, int h);

#endif
