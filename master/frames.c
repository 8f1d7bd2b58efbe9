/*
 * frames.c: what the master does with each finished image (named by the
 * frame loop, common/frameloop.c: the -o pattern or the 'render FILE'
 * argument; relative names under the scene's directory when started
 * from the pvm console), writes it
 * as PNG through a temporary file and a rename (common/png_out.c),
 * appends a timing row (per-phase maximum over PEs, as the paper's
 * Tables 1 and 2), shows progress on a terminal, and prints the median
 * of each phase at the end.
 */
#include <errno.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "master.h"
#include "outfile.h"
#include "png_out.h"
#include "timing.h"

int frames_write(master *m, png_out *po, const char *name,
                 const msg_image *img, const scene *s, char *err,
                 size_t errlen)
{
    if (img->format != MSG_IMG_FLOAT)  /* PE 0 quantised it already */
        return png_out_write8(po, name, img->width, img->height,
                              img->format == MSG_IMG_RGBA8 ? 4 : 3,
                              img->pix8, err, errlen) < 0 ? -1 : 0;
    return png_out_write(po, name, img->width, img->height, img->rgba,
                         s->p.background, m->o.alpha, err, errlen) < 0
        ? -1 : 0;
}

void frames_timing_open(master *m)
{
    if (m->o.timing == NULL)
        return;
    char err[1200];

    m->timing = timing_open(m->o.timing, err, sizeof err);
    if (m->timing == NULL)
        master_die(m, "%s", err);
}

void frames_record(master *m, const msg_image *img, const master_cost *c)
{
    master_row *r;

    if (m->nrows == m->rows_cap) {
        int cap = m->rows_cap ? m->rows_cap * 2 : 64;
        master_row *q = realloc(m->rows, (size_t)cap * sizeof *q);
        if (q == NULL)
            master_die(m, "out of memory");
        m->rows = q;
        m->rows_cap = cap;
    }
    r = &m->rows[m->nrows++];
    r->frame = img->frame - 1;  /* the index in the frame file names */
    r->setup = img->tmax.setup_ms;
    r->render = img->tmax.render_ms;
    r->composite = img->tmax.composite_ms;
    r->collect = img->tmax.collect_ms;
    r->write = c->write_ms;
    r->total = c->total_ms;
    r->composite_bytes = img->tmax.composite_bytes;
    r->collect_bytes = img->tmax.collect_bytes;
    if (m->timing) {
        timing_row t;
        memset(&t, 0, sizeof t);
        t.frame = r->frame;
        t.pes = m->o.npes;
        t.setup_ms = r->setup;
        t.render_ms = r->render;
        t.composite_ms = r->composite;
        t.collect_ms = r->collect;
        t.write_ms = r->write;
        t.total_ms = r->total;
        t.write_cpu_ms = c->write_cpu_ms;
        t.main_cpu_ms = c->main_cpu_ms;
        t.composite_bytes = r->composite_bytes;
        t.collect_bytes = r->collect_bytes;
        t.imbalance = img->imbalance;
        t.npe_ms = img->npes;
        t.pe_ms = img->pe_ms;
        t.pe0_serial_ms = img->serial_ms;
        t.classify_ms = img->tmax.classify_ms;
        t.shade_ms = img->tmax.shade_ms;
        t.vp_composite_ms = img->tmax.vp_composite_ms;
        t.warp_ms = img->t0.warp_ms;
        t.nonempty_voxels = img->tmax.nonempty_voxels;
        t.bytes_per_voxel = img->tmax.nonempty_voxels
            ? (double)img->tmax.classified_bytes
                  / (double)img->tmax.nonempty_voxels : 0.0;
        t.effects = img->tmax.effects;
        t.rebuilt = img->tmax.rebuilt;
        if (timing_write(m->timing, &t) != 0)
            master_die(m, "cannot write '%s': %s", m->o.timing,
                       strerror(errno));
    }
}

void frames_progress(const master *m)
{
    double secs;

    if (m->o.quiet || m->o.stats || !isatty(2))
        return;
    secs = (clk_mono_ms() - m->t_start) / 1e3;
    /* frames from standard input can outrun the scene's count */
    if (m->o.frames_hint > 0 && m->frame <= m->o.frames_hint)
        fprintf(stderr, "\rmaster: frame %d of %d, %.1f frames/s   ",
                m->frame, m->o.frames_hint,
                secs > 0 ? m->frame / secs : 0.0);
    else
        fprintf(stderr, "\rmaster: frame %d, %.1f frames/s   ", m->frame,
                secs > 0 ? m->frame / secs : 0.0);
}

static double median_of(const master *m, size_t off, double *scratch)
{
    int i;
    for (i = 0; i < m->nrows; i++)
        scratch[i] = *(const double *)((const char *)&m->rows[i] + off);
    return timing_median(scratch, (size_t)m->nrows);
}

void frames_summary(master *m)
{
    static const struct {
        const char *name;
        size_t off;
    } ph[] = {
        { "setup", offsetof(master_row, setup) },
        { "render", offsetof(master_row, render) },
        { "composite", offsetof(master_row, composite) },
        { "collect", offsetof(master_row, collect) },
        { "write", offsetof(master_row, write) },
        { "total", offsetof(master_row, total) },
    };
    double *scratch;
    uint64_t cb = 0, kb = 0;
    size_t i;
    int k;

    if (m->timing) {
        fclose(m->timing);
        m->timing = NULL;
    }
    if (m->nrows == 0 || m->o.quiet)
        return;
    if (isatty(2) && !m->o.stats)
        fputc('\n', stderr);
    scratch = malloc((size_t)m->nrows * sizeof *scratch);
    if (scratch == NULL)
        return;
    for (k = 0; k < m->nrows; k++) {
        cb += m->rows[k].composite_bytes;
        kb += m->rows[k].collect_bytes;
    }
    printf("master: %d frames on %d PEs (zlib %s, route %s, shm %s); "
           "median ms per phase, max over PEs:\n", m->nrows, m->o.npes,
           m->o.no_zlib ? "off" : m->o.zlib_local ? "on" : "across hosts",
           m->o.no_direct ? "via pvmd" : "direct",
           m->o.no_shm ? "off" : "on one host");
    printf("| PEs |");
    for (i = 0; i < sizeof ph / sizeof ph[0]; i++)
        printf(" %s |", ph[i].name);
    printf(" composite bytes | collect bytes |\n|---|");
    for (i = 0; i < sizeof ph / sizeof ph[0]; i++)
        printf("---|");
    printf("---|---|\n| %d |", m->o.npes);
    for (i = 0; i < sizeof ph / sizeof ph[0]; i++)
        printf(" %.2f |", median_of(m, ph[i].off, scratch));
    printf(" %llu | %llu |\n", (unsigned long long)(cb / (uint64_t)m->nrows),
           (unsigned long long)(kb / (uint64_t)m->nrows));
    fflush(stdout);
    free(scratch);
}
