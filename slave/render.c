/*
 * render.c: one PE's part of a frame.  Reads only its own k-d brick plus
 * a ghost border from the volume file, renders it with our shear-warp
 * library into the intermediate image shared by all bricks of the view
 * (Lacroute & Levoy 1994), binary-swap composites in visibility order
 * (Ma et al. 1994), and collects the pieces at PE 0, which warps the
 * assembled intermediate image once and sends the final image to the
 * master.  Compositing in the shared sheared space and warping once is
 * what makes the result independent of P up to float rounding.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "kd.h"
#include "slave.h"

static double mono_ms(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec * 1e3 + t.tv_nsec / 1e6;
}

static double real_s(void)
{
    struct timespec t;
    clock_gettime(CLOCK_REALTIME, &t);
    return (double)t.tv_sec + t.tv_nsec / 1e9;
}

void render_init(slave *s)
{
    s->ctx = vp_context_new();
    if (s->ctx == NULL)
        slave_fail(s, "out of memory for a renderer context");
    vp_params_default(&s->p);
    bswap_init(&s->bs, MSG_TAG_FOLD, MSG_TAG_SWAP);
    collect_init(&s->col);
    msg_buf_init(&s->sb);
}

void render_free(slave *s)
{
    vp_context_free(s->ctx);
    free(s->vol);
    free(s->voxels);
    free(s->img);
    free(s->full);
    free(s->final);
    bswap_free(&s->bs);
    collect_free(&s->col);
    msg_buf_free(&s->sb);
}

/* Make *p hold at least n floats (grow only). */
static void reserve(slave *s, float **p, size_t *cap, size_t n)
{
    if (n <= *cap)
        return;
    free(*p);
    *p = malloc(n * sizeof(float));
    if (*p == NULL)
        slave_fail(s, "out of memory for %zu floats", n);
    *cap = n;
}

void render_volume(slave *s, const void *buf, size_t len)
{
    char err[1200];
    vp_brick b;
    size_t n = 1, ts;
    int a, me = s->init.rank;

    if (s->vol == NULL) {
        s->vol = malloc(sizeof *s->vol);
        if (s->vol == NULL)
            slave_fail(s, "out of memory");
    }
    if (msg_unpack_volume(s->vol, buf, len, err, sizeof err))
        slave_fail(s, "%s", err);
    if (s->vol->nbricks != s->init.size)
        slave_fail(s, "volume message: %d bricks for %d PEs",
                   s->vol->nbricks, s->init.size);
    memset(&b, 0, sizeof b);
    for (a = 0; a < 3; a++) {
        size_t g = (size_t)s->vol->ghost;
        b.dim[a] = s->vol->vf.dim[a];
        b.lo[a] = s->vol->lo[me][a];
        b.hi[a] = s->vol->hi[me][a];
        b.glo[a] = b.lo[a] > g ? b.lo[a] - g : 0;
        b.ghi[a] = b.hi[a] + g < b.dim[a] ? b.hi[a] + g : b.dim[a];
        n *= b.ghi[a] - b.glo[a];
    }
    ts = vp_type_size(s->vol->vf.type);
    free(s->voxels);
    s->voxels = malloc(n * ts);
    if (s->voxels == NULL)
        slave_fail(s, "out of memory for a brick of %zu voxels", n);
    /* only my brick and its ghost border are read from the file */
    if (vp_volfile_read(&s->vol->vf, b.glo, b.ghi, s->voxels, err,
                        sizeof err) < 0) {
        if (s->remote)      /* the master read it on its host */
            slave_fail(s, "on host %s: %s (every host needs the volume "
                       "file at the same path)", s->host, err);
        slave_fail(s, "%s", err);
    }
    if (vp_volume_set(s->ctx, &b, s->vol->vf.type, s->voxels) < 0)
        slave_fail(s, "volume '%s': %s", s->vol->vf.path,
                   vp_error(s->ctx));
    {
        double m[12];
        vp_volfile_xform(&s->vol->vf, m);
        if (vp_volume_xform_set(s->ctx, m) < 0)
            slave_fail(s, "volume '%s': %s", s->vol->vf.path,
                       vp_error(s->ctx));
    }
}

/* Visibility order of the PEs' bricks for the current view: walk the
 * k-d tree viewer-side first (kd_visibility_order).  The split stays in
 * index space, so the direction to the viewer is taken in voxel
 * coordinates, through the volume's index-to-world transform
 * (vp_view_toward). */
static void brick_order(slave *s, int *order)
{
    double d[3];

    if (vp_view_toward(s->ctx, d) < 0)
        slave_fail(s, "view: %s", vp_error(s->ctx));
    if (kd_visibility_order(order, (const size_t (*)[3])s->vol->lo,
                            (const size_t (*)[3])s->vol->hi, s->init.size,
                            d) != 0)
        slave_fail(s, "the bricks of the volume message are not a k-d "
                   "split in leaf order");
}

static void fill_stats(slave *s, msg_timing *t)
{
    vp_stats st;

    vp_stats_get(s->ctx, &st);
    t->classify_ms = st.classify_ms;
    t->shade_ms = st.shade_ms;
    t->vp_composite_ms = st.composite_ms;
    t->warp_ms = st.warp_ms;
    t->classified_bytes = st.classified_bytes;
    t->nonempty_voxels = st.nonempty_voxels;
    t->bytes_per_voxel = st.bytes_per_voxel;
    t->rebuilt = st.rebuilt;
    t->effects = st.effects;
}

static double dmax(double a, double b)
{
    return a > b ? a : b;
}

/* PE 0: the maximum over PEs of each phase, sums of bytes. */
static void reduce_times(slave *s, msg_timing *mx)
{
    int i;

    *mx = s->times[0];
    mx->composite_bytes = 0;
    mx->collect_bytes = 0;
    mx->nonempty_voxels = 0;
    mx->classified_bytes = 0;
    for (i = 0; i < s->init.size; i++) {
        const msg_timing *t = &s->times[i];
        mx->setup_ms = dmax(mx->setup_ms, t->setup_ms);
        mx->render_ms = dmax(mx->render_ms, t->render_ms);
        mx->composite_ms = dmax(mx->composite_ms, t->composite_ms);
        mx->collect_ms = dmax(mx->collect_ms, t->collect_ms);
        mx->classify_ms = dmax(mx->classify_ms, t->classify_ms);
        mx->shade_ms = dmax(mx->shade_ms, t->shade_ms);
        mx->vp_composite_ms = dmax(mx->vp_composite_ms, t->vp_composite_ms);
        mx->composite_bytes += t->composite_bytes;
        mx->collect_bytes += t->collect_bytes;
        mx->nonempty_voxels += t->nonempty_voxels;
        mx->classified_bytes += t->classified_bytes;
        mx->rebuilt |= t->rebuilt;
        mx->effects |= t->effects;
    }
}

void render_frame(slave *s, const void *buf, size_t len)
{
    char err[512];
    msg_frame f;
    msg_timing *t = &s->times[s->init.rank];
    vp_interm im;
    bswap_rect bbox, region;
    int order[MSG_MAX_PES], y, rc;
    double t0, t1;
    size_t n, rw;

    t0 = mono_ms();
    if (s->vol == NULL)
        slave_fail(s, "frame message before the volume");
    if (msg_unpack_frame(&f, &s->p, buf, len, err, sizeof err))
        slave_fail(s, "%s", err);
    if (vp_params_set(s->ctx, &s->p) < 0)
        slave_fail(s, "frame %d: %s", f.frame, vp_error(s->ctx));
    memset(t, 0, sizeof *t);
    /* setup: from the master's send to here (one host: same clock) */
    t->setup_ms = dmax(0, (real_s() - f.t_sent) * 1e3);
    if (s->init.delay_ms > 0)
        usleep((useconds_t)s->init.delay_ms * 1000u);

    t0 = mono_ms();
    if (vp_render_interm(s->ctx, &im) < 0)
        slave_fail(s, "frame %d: %s", f.frame, vp_error(s->ctx));
    t1 = mono_ms();
    t->render_ms = t1 - t0;
    fill_stats(s, t);

    /* my copy of the intermediate image: zero outside the bbox */
    n = (size_t)im.w * (size_t)im.h * 4;
    reserve(s, &s->img, &s->img_cap, n ? n : 4);
    memset(s->img, 0, n * sizeof(float));
    bbox.x0 = im.x0, bbox.y0 = im.y0, bbox.x1 = im.x1, bbox.y1 = im.y1;
    if (!bswap_rect_empty(&bbox)) {
        rw = (size_t)(bbox.x1 - bbox.x0) * 4;
        for (y = bbox.y0; y < bbox.y1; y++) {
            size_t off = ((size_t)y * (size_t)im.w + (size_t)bbox.x0) * 4;
            memcpy(s->img + off, im.rgba + off, rw * sizeof(float));
        }
    }

    t0 = mono_ms();
    brick_order(s, order);
    rc = bswap_run(&s->bs, s->c, order, s->img, im.w, im.h, &bbox,
                   &region);
    if (rc)
        slave_fail(s, "frame %d: %s", f.frame, s->bs.err);
    t1 = mono_ms();
    t->composite_ms = t1 - t0;
    t->composite_bytes = s->bs.bytes_sent;

    if (s->init.rank != 0) {
        t0 = mono_ms();
        rc = collect_send(&s->col, s->c, f.frame, s->img, im.w, &bbox,
                          s->zlib, t);
        if (rc)
            slave_fail(s, "frame %d: %s", f.frame, s->col.err);
        return;
    }

    /* PE 0: gather, warp once, send the image */
    {
        msg_image mi;
        msg_timing mx;
        size_t fn = (size_t)s->p.width * (size_t)s->p.height * 4;

        t0 = mono_ms();
        reserve(s, &s->full, &s->full_cap, n ? n : 4);
        reserve(s, &s->final, &s->final_cap, fn);
        rc = collect_gather(&s->col, s->c, f.frame, s->img, &bbox, s->full,
                            im.w, im.h, s->times);
        if (rc)
            slave_fail(s, "frame %d: %s", f.frame, s->col.err);
        /* collect ends when the intermediate image is assembled; the
         * single warp is timed on its own */
        t->collect_ms = mono_ms() - t0;
        t0 = mono_ms();
        if (vp_warp(s->ctx, s->full, im.w, im.h, s->final) < 0)
            slave_fail(s, "frame %d: warp: %s", f.frame, vp_error(s->ctx));
        t->warp_ms = mono_ms() - t0;
        reduce_times(s, &mx);
        memset(&mi, 0, sizeof mi);
        mi.frame = f.frame;
        mi.width = s->p.width;
        mi.height = s->p.height;
        mi.tmax = mx;
        mi.t0 = *t;
        {   /* this frame's load balance: the renderer's own count of
             * non-empty voxels per brick, max over mean */
            uint64_t mxv = 0, sum = 0;
            int i;
            for (i = 0; i < s->init.size; i++) {
                sum += s->times[i].nonempty_voxels;
                if (s->times[i].nonempty_voxels > mxv)
                    mxv = s->times[i].nonempty_voxels;
            }
            mi.imbalance = sum ? (double)mxv * s->init.size / (double)sum
                : 1.0;
        }
        if (msg_pack_image(&s->sb, &mi, s->final))
            slave_fail(s, "out of memory for the image message");
        rc = comm_send(s->c, COMM_MASTER, MSG_TAG_IMAGE, s->sb.p,
                       s->sb.len);
        if (rc)
            slave_fail(s, "frame %d: send image: %s", f.frame, s->c->err);
    }
}
