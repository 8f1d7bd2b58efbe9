/*
 * kd.h: k-d decomposition of a volume into P bricks (any P >= 1),
 * balanced on the number of non-transparent voxels, as the slaves of the
 * binary-swap renderer need (Ma et al. 1994 split the volume by a k-d
 * tree so that every split plane separates the PEs into two groups of
 * adjacent bricks, which keeps a visibility order for any view).
 *
 * The counts live on a coarse grid of cells (cell^3 voxels each); the
 * caller feeds the voxels slab by slab (kd_grid_add_slab) so the whole
 * volume never has to be in memory at once.  Splits fall on cell
 * boundaries.  Recursion: a box holding P bricks is cut across its
 * longest axis (in cells) into parts for floor(P/2) and ceil(P/2) bricks
 * at the cut that best matches the count ratio; empty volumes are split
 * by voxel count instead.
 *
 * Who calls it: the master (master/setup.c), tests/unit/test_kd.c.
 * Library code: never prints or exits.
 */
#ifndef KD_H
#define KD_H

#include <stddef.h>
#include <stdint.h>
#include "vp.h"

enum {
    KD_OK = 0,
    KD_ERR_NOMEM = -1,
    KD_ERR_ARG = -2
};

typedef struct kd_grid {
    size_t dim[3];      /* volume dims in voxels */
    size_t cell;        /* cell edge in voxels, >= 1 */
    size_t g[3];        /* cells per axis: ceil(dim / cell) */
    uint64_t *count;    /* g[0]*g[1]*g[2] non-empty counts, owned */
    uint64_t *sum;      /* NULL, or (g[0]+1)(g[1]+1)(g[2]+1) prefix sums of
                           count (kd_grid_prefix), owned: 8 bytes a cell
                           more, at most 32 MiB */
} kd_grid;

/* A grid for a volume; cell 0 chooses the smallest edge that keeps the
 * grid at or under 4 M cells.  NULL on bad dims or no memory. */
kd_grid *kd_grid_new(const size_t dim[3], size_t cell);
void kd_grid_free(kd_grid *g);                  /* NULL-safe */

/* What makes a voxel non-empty, as the renderer decides it
 * (vp__classify): its scalar opacity exceeds min_opacity and, with a
 * gradient ramp (n >= 2), so does scalar opacity times the gradient
 * ramp at the gradient magnitude in world units (central differences,
 * one-sided at the faces of the voxels given, divided by the spacing;
 * the renderer quantises that magnitude on the ramp's breakpoints, so a
 * voxel on the edge of the threshold may count differently). */
typedef struct kd_tf {
    const vp_ramp *scalar;      /* scalar opacity */
    const vp_ramp *gradient;    /* NULL or n < 2: no gradient opacity */
    float min_opacity;
    double spacing[3];          /* world length of an index step, > 0 */
} kd_tf;

/* Count the non-empty voxels of z-slices [z0, z1) and add them to the
 * grid.  voxels holds the full x-y planes [vz0, vz1) (x fastest, in the
 * given type), vz0 <= z0 <= z1 <= vz1: give the plane before and after
 * the slab where the volume goes on, so that gradients are the whole
 * volume's.  Returns 0, KD_ERR_ARG or KD_ERR_NOMEM. */
int kd_grid_add_slab(kd_grid *g, size_t z0, size_t z1, const void *voxels,
                     size_t vz0, size_t vz1, int type, const kd_tf *tf);

/* Build the prefix sums of the counts (a summed-area table: entry
 * (x, y, z) holds the cells [0,x) x [0,y) x [0,z)), so that the count of
 * any cell box takes 8 lookups: kd_grid_sum then costs O(1) and
 * kd_move_cuts needs them.  Call after the last kd_grid_add_slab;
 * kd_grid_add_slab and kd_grid_weigh drop them (the counts change).
 * Returns 0 or KD_ERR_NOMEM (g keeps no sums then). */
int kd_grid_prefix(kd_grid *g);

/* Non-empty voxels in the cell-aligned box [lo, hi) (voxel coords). */
uint64_t kd_grid_sum(const kd_grid *g, const size_t lo[3],
                     const size_t hi[3]);

/* Split the volume into P bricks: lo[i], hi[i] for i < P.  Bricks are in
 * k-d leaf order.  counts[i] (may be NULL) receives each brick's
 * non-empty voxels; *imbalance (may be NULL) max/mean of them (1 = ideal;
 * 1 when the volume is empty).  Returns 0, KD_ERR_ARG (P < 1 or more
 * bricks than cells, message in err) or KD_ERR_NOMEM. */
int kd_split(const kd_grid *g, int P, size_t (*lo)[3], size_t (*hi)[3],
             uint64_t *counts, double *imbalance, char *err, size_t errlen);

/* Balance on measured time: re-weigh the cells of g so that each brick
 * [lo[i], hi[i]) of a split of g (bricks cover the volume, cell-aligned
 * except at the far faces) carries a total proportional to cost[i] (its
 * measured render time), spread over its cells in proportion to their
 * counts (by voxel volume in a brick with no count).  A kd_split of the
 * re-weighed grid then balances the predicted times.  The total weight
 * becomes about 2^40 whatever the counts.  Returns 0, or KD_ERR_ARG (P
 * < 1, a negative or non-finite cost, all costs 0, message in err). */
int kd_grid_weigh(kd_grid *g, int P, const size_t (*lo)[3],
                  const size_t (*hi)[3], const double *cost, char *err,
                  size_t errlen);

/* Re-balance on measured time without re-reading: move the cuts of the
 * k-d split lo[i], hi[i] (in leaf order, as kd_split made it; each brick
 * cell-aligned except at the volume's far faces) within the boxes the
 * PEs hold, hold_lo[i], hold_hi[i] (each containing brick i), so that
 * the bricks' predicted times balance.  Cells are weighed as
 * kd_grid_weigh does with cost[i], brick i's measured time on the
 * bricks meas_lo[i], meas_hi[i] (a split of the volume as lo, hi are;
 * NULL: lo, hi themselves; they differ when a frame was sent with
 * moved cuts before the times of the one before came back), and
 * extra[i] (NULL: none) a fixed time PE i spends each frame whatever
 * its brick (PE 0's warp and image send), which the brick's cells must
 * make up for: each side of a cut weighs its cells plus its bricks'
 * fixed times.  Without a
 * copy of the grid: a box's predicted time is
 * summed from the prefix sums of g (kd_grid_prefix), O(P) lookups, so a
 * move costs O(P log P) lookups per cell along each cut axis (at P = 2
 * on a 128-cell axis, about 2000), whatever the grid's size.  Each cut,
 * parent first, moves the fraction step (0 < step <= 1) of the way to
 * where its two sides' weights stand as their brick counts (floor(n/2)
 * : the rest), on a cell boundary, and never so far that a brick leaves
 * its held box or empties.  lo, hi are updated in place; *pred (may be
 * NULL) is the predicted max/mean time after the move.  Returns 0,
 * KD_ERR_ARG (bad P, step or cost, no prefix sums, a measured brick
 * outside the volume, bricks that are not
 * a k-d split, a held box that does not contain its brick; message in
 * err) or KD_ERR_NOMEM. */
int kd_move_cuts(const kd_grid *g, int P, const size_t (*hold_lo)[3],
                 const size_t (*hold_hi)[3], const size_t (*meas_lo)[3],
                 const size_t (*meas_hi)[3], size_t (*lo)[3],
                 size_t (*hi)[3], const double *cost, const double *extra,
                 double step, double *pred, char *err, size_t errlen);

/* The view's key for balancing: 2 * a + s, where a is the index axis
 * (0..2) along which the direction toward the viewer has its largest
 * component and s is 1 when that component is positive, else 0: the
 * principal viewing axis and side of the shear-warp factorisation (Lacroute
 * & Levoy 1994), which decide how a brick's cells are visited and so
 * what they cost.  view is the 4x4 world-to-eye matrix (row-major, eye
 * +z toward the viewer), xf the 3x4 index-to-world transform
 * (vp_volfile_xform); the direction is that of vp_view_toward.  -1 when
 * the two make a singular map. */
int kd_view_key(const double view[16], const double xf[12]);
#define KD_VIEW_KEYS 6          /* keys kd_view_key returns: 0..5 */

/* Front-to-back visibility order of the P bricks of kd_split (in its
 * leaf order) for parallel rays: toward_viewer is the direction to the
 * viewer in voxel coordinates.  The k-d tree is rebuilt from the leaf
 * order (left half floor(P/2) bricks, right half the rest) and walked
 * viewer-side child first, which is valid for every ray because each
 * split plane is crossed at most once.  order[k] = brick at position k.
 * Returns 0, or KD_ERR_ARG if the bricks are not a k-d split. */
int kd_visibility_order(int *order, const size_t (*lo)[3],
                        const size_t (*hi)[3], int P,
                        const double toward_viewer[3]);

#endif
