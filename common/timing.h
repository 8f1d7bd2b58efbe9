/*
 * timing.h: the per-frame timing CSV that '--timing FILE.csv' writes,
 * one schema for the master (P PEs) and vprender (one process): the
 * header names the columns (README, "Timing CSV"), each frame appends one
 * row and flushes it, so a run that stops early leaves whole rows.
 *
 * Who calls it: master/frames.c, master/vprender.c, and the benchmarks
 * (timing_median).  Library code: never prints or exits.
 */
#ifndef TIMING_H
#define TIMING_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

/* One frame's row.  Times in ms; the phases are the maximum over PEs
 * (a single process: its own times, the parallel phases 0). */
typedef struct timing_row {
    int frame;                  /* 0-based, as in the output file names */
    int pes;                    /* P; 1 for vprender */
    double setup_ms;            /* frame message sent -> render starts */
    double render_ms;           /* the renderer (vp_render[_interm]) */
    double composite_ms;        /* binary-swap */
    double collect_ms;          /* compress, send, assemble, warp */
    double write_ms;            /* the PNG */
    double total_ms;            /* the whole frame as the caller saw it */
    uint64_t composite_bytes;   /* sent during binary-swap, all PEs */
    uint64_t collect_bytes;     /* sent during collect, all PEs */
    double imbalance;           /* max/mean non-empty voxels per PE, >= 1 */
    int npe_ms;                 /* entries of pe_ms; 0 writes an empty field */
    const double *pe_ms;        /* borrowed: each PE's render time as the
                                   k-d balance sees it (msg_timing's
                                   balance_ms), written space-separated */
    double classify_ms;         /* renderer stages (vp_stats) */
    double shade_ms;
    double vp_composite_ms;
    double warp_ms;
    uint64_t nonempty_voxels;   /* classified non-empty voxels */
    double bytes_per_voxel;     /* classified bytes per non-empty voxel */
    unsigned effects;           /* VP_FX_* (written as names) */
    unsigned rebuilt;           /* VP_BUILT_* (written as names) */
    double write_cpu_ms;        /* CPU time of the PNG write */
    double main_cpu_ms;         /* the master's main thread's CPU time for
                                 * the frame (receive, send, hand over);
                                 * vprender: 0 */
    double pe0_serial_ms;       /* PE 0's CPU time for the image of the
                                   frame before (warp, conversion, send),
                                   which the balancer adds to its load;
                                   vprender: 0 */
} timing_row;

/* Create path and write the header.  Returns the stream, or NULL with
 * "cannot write 'PATH': reason" in err. */
FILE *timing_open(const char *path, char *err, size_t errlen);

/* Append r and flush.  0, or -1 (errno set) when the write failed. */
int timing_write(FILE *f, const timing_row *r);

/* The median of v[0..n) (n >= 1), sorting v in place: the one median of
 * the frames summary and the benchmarks. */
double timing_median(double *v, size_t n);

#endif
