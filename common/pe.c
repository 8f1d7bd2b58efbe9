/*
 * pe.c: one PE's brick and its part of a frame (see pe.h): brick loading,
 * rendering (volpack), binary-swap, collect, the single warp at PE 0 and
 * the image message to the master.
 */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "clock.h"
#include "kd.h"
#include "pe.h"
#include "png_out.h"

static double dmax(double a, double b)
{
    return a > b ? a : b;
}

/* Keep the first message of an error in p->err; returns code. */
static int fail(pe *p, int code, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
static int fail(pe *p, int code, const char *fmt, ...)
{
    va_list ap;

    va_start(ap, fmt);
    vsnprintf(p->err, sizeof p->err, fmt, ap);
    va_end(ap);
    return code;
}

int pe_init(pe *p, comm *c, const pe_opts *o)
{
    memset(p, 0, sizeof *p);
    p->c = c;
    if (o)
        p->o = *o;
    vp_params_default(&p->p);
    bswap_init(&p->bs, MSG_TAG_FOLD, MSG_TAG_SWAP);
    collect_init(&p->col);
    msg_buf_init(&p->sb);
    p->ctx = vp_context_new();
    if (p->ctx == NULL)
        return fail(p, PE_ERR_NOMEM, "out of memory for a renderer context");
    return 0;
}

void pe_free(pe *p)
{
    if (p == NULL)
        return;
    vp_context_free(p->ctx);
    free(p->vol);
    free(p->voxels);
    free(p->img);
    free(p->final);
    free(p->final8);
    free(p->ahead_buf);
    free(p->cur_buf);
    bswap_free(&p->bs);
    collect_free(&p->col);
    msg_buf_free(&p->sb);
    memset(p, 0, sizeof *p);
}

/* Make *f hold at least n floats (grow only); 0 or PE_ERR_NOMEM. */
static int reserve(pe *p, float **f, size_t *cap, size_t n)
{
    if (n <= *cap)
        return 0;
    /* half again, from the first block on: over an orbit the
     * intermediate image grows by a few pixels at a time, and each
     * fresh block is paid for by first touches (common/pvm-notes.md
     * §3.2) */
    n += n / 2;
    free(*f);
    *cap = 0;
    *f = malloc(n * sizeof(float));
    if (*f == NULL)
        return fail(p, PE_ERR_NOMEM, "out of memory for %zu floats", n);
    *cap = n;
    return 0;
}

/* When it must grow, room for the largest frame of any view
 * (p->img_most), so that an orbit, whose frames grow towards 45 degrees,
 * fills the block instead of moving it. */
int pe_image_reserve(pe *p, int w, int h)
{
    size_t n = (size_t)w * (size_t)h * 4;

    if (n <= p->img_cap)
        return 0;
    if (n < p->img_most * 4)
        n = p->img_most * 4;
    return reserve(p, &p->img, &p->img_cap, n ? n : 4);
}

int pe_volume(pe *p, const void *buf, size_t len)
{
    char err[1200];
    vp_brick b;
    size_t n = 1, ts;
    int a, me = p->c->rank;
    double m[12];

    if (p->vol == NULL) {
        p->vol = malloc(sizeof *p->vol);
        if (p->vol == NULL)
            return fail(p, PE_ERR_NOMEM, "out of memory");
    }
    if (msg_unpack_volume(p->vol, buf, len, err, sizeof err))
        return fail(p, PE_ERR_MSG, "%s", err);
    if (p->vol->nbricks != p->c->size)
        return fail(p, PE_ERR_MSG, "volume message: %d bricks for %d PEs",
                    p->vol->nbricks, p->c->size);
    memset(&b, 0, sizeof b);
    for (a = 0; a < 3; a++) {
        size_t g = (size_t)p->vol->ghost;
        b.dim[a] = p->vol->vf.dim[a];
        b.lo[a] = p->vol->lo[me][a];
        b.hi[a] = p->vol->hi[me][a];
        b.glo[a] = b.lo[a] > g ? b.lo[a] - g : 0;
        b.ghi[a] = b.hi[a] + g < b.dim[a] ? b.hi[a] + g : b.dim[a];
        n *= b.ghi[a] - b.glo[a];
    }
    ts = vp_type_size(p->vol->vf.type);
    free(p->voxels);
    p->voxels = malloc(n * ts);
    if (p->voxels == NULL)
        return fail(p, PE_ERR_NOMEM, "out of memory for a brick of %zu "
                    "voxels", n);
    /* only my brick and its ghost border are read from the file */
    if (vp_volfile_read(&p->vol->vf, b.glo, b.ghi, p->voxels, err,
                        sizeof err) < 0) {
        if (p->o.remote)    /* the master read it on its host */
            return fail(p, PE_ERR_VOLUME, "on host %s: %s (every host "
                        "needs the volume file at the same path)",
                        p->o.host, err);
        return fail(p, PE_ERR_VOLUME, "%s", err);
    }
    if (vp_volume_set(p->ctx, &b, p->vol->vf.type, p->voxels) < 0)
        return fail(p, PE_ERR_VOLUME, "volume '%s': %s", p->vol->vf.path,
                    vp_error(p->ctx));
    memcpy(p->own_lo, p->vol->lo, sizeof p->own_lo);
    memcpy(p->own_hi, p->vol->hi, sizeof p->own_hi);
    vp_volfile_xform(&p->vol->vf, m);
    if (vp_volume_xform_set(p->ctx, m) < 0)
        return fail(p, PE_ERR_VOLUME, "volume '%s': %s", p->vol->vf.path,
                    vp_error(p->ctx));
    return 0;
}

/* Pass a message from my tree parent (or the master) down the tree,
 * *bytes = what was sent; 0 or PE_ERR_COMM. */
static int forward(pe *p, int tag, const void *buf, size_t len,
                   uint64_t *bytes)
{
    *bytes = 0;
    if (collect_tree_forward(p->c, tag, buf, len, bytes))
        return fail(p, PE_ERR_COMM, "rebroadcast of a %s message: %s",
                    msg_tag_name(tag), p->c->err);
    return 0;
}

/* PE 0 with other PEs: if the master's next message is there, take it
 * and pass it down the tree now (pe_ahead); 0 or PE_ERR_*.  At most
 * one is held: the master has at most two frames in flight, and it
 * sends no volume or quit before the image of this frame is back. */
static int ahead_take(pe *p)
{
    void *buf;
    size_t len;
    int tag, rc;

    if (p->c->rank != 0 || p->c->size < 2 || p->ahead)
        return 0;
    rc = comm_recv_timed(p->c, COMM_MASTER, COMM_ANY, 0, &buf, &len, NULL,
                         &tag);
    if (rc == COMM_ERR_TIMEOUT)
        return 0;
    if (rc)
        return fail(p, PE_ERR_COMM, "receive from the master: %s",
                    p->c->err);
    if (len > p->ahead_cap) {
        free(p->ahead_buf);
        p->ahead_cap = 0;
        p->ahead_buf = malloc(len);
        if (p->ahead_buf == NULL)
            return fail(p, PE_ERR_NOMEM, "out of memory for a %zu-byte "
                        "message", len);
        p->ahead_cap = len;
    }
    if (len > 0)
        memcpy(p->ahead_buf, buf, len);
    p->ahead_len = len;
    p->ahead_tag = tag;
    p->ahead = 1;
    return forward(p, tag, buf, len, &p->ahead_bytes);
}

/* Visibility order of the PEs' bricks for the current view: walk the
 * k-d tree viewer-side first (kd_visibility_order).  The split stays in
 * index space, so the direction to the viewer is taken in voxel
 * coordinates, through the volume's index-to-world transform
 * (vp_view_toward). */
static int brick_order(pe *p, int *order)
{
    double d[3];

    if (vp_view_toward(p->ctx, d) < 0)
        return fail(p, PE_ERR_RENDER, "view: %s", vp_error(p->ctx));
    if (kd_visibility_order(order, (const size_t (*)[3])p->own_lo,
                            (const size_t (*)[3])p->own_hi, p->c->size,
                            d) != 0)
        return fail(p, PE_ERR_MSG, "the bricks of the volume message are "
                    "not a k-d split in leaf order");
    return 0;
}

static void fill_stats(pe *p, msg_timing *t)
{
    vp_stats st;

    vp_stats_get(p->ctx, &st);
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

/* PE 0: the maximum over PEs of each phase, sums of bytes. */
static void reduce_times(const pe *p, msg_timing *mx)
{
    int i;

    *mx = p->times[0];
    mx->composite_bytes = 0;
    mx->collect_bytes = 0;
    mx->nonempty_voxels = 0;
    mx->classified_bytes = 0;
    for (i = 0; i < p->c->size; i++) {
        const msg_timing *t = &p->times[i];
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

/* This frame's load balance: the renderer's own count of non-empty
 * voxels per brick, max over mean. */
static double imbalance(const pe *p)
{
    uint64_t mxv = 0, sum = 0;
    int i;

    for (i = 0; i < p->c->size; i++) {
        sum += p->times[i].nonempty_voxels;
        if (p->times[i].nonempty_voxels > mxv)
            mxv = p->times[i].nonempty_voxels;
    }
    return sum ? (double)mxv * p->c->size / (double)sum : 1.0;
}

int pe_composite(pe *p, int frame, const int *order, int w, int h,
                 bswap_rect *bbox)
{
    msg_timing *t = &p->times[p->c->rank];
    double t0;
    int rc;

    t0 = clk_mono_ms();
    rc = bswap_run(&p->bs, p->c, order, p->img, w, h, bbox, &p->region);
    if (rc)
        return fail(p, PE_ERR_COMM, "frame %d: %s", frame, p->bs.err);
    t->composite_ms = clk_mono_ms() - t0;
    t->composite_bytes = p->bs.bytes_sent;

    if (p->c->rank != 0) {
        rc = collect_send(&p->col, p->c, frame, p->img, w, bbox, p->o.zlib,
                          t);
        if (rc)
            return fail(p, PE_ERR_COMM, "frame %d: %s", frame, p->col.err);
        return 0;
    }
    t0 = clk_mono_ms();
    rc = collect_gather(&p->col, p->c, frame, p->img, bbox, w, h, p->times);
    if (rc)
        return fail(p, PE_ERR_COMM, "frame %d: %s", frame, p->col.err);
    /* collect ends when the intermediate image is assembled; the single
     * warp is timed on its own */
    t->collect_ms = clk_mono_ms() - t0;
    return 0;
}

/* vp_warp_bands' band function: final rows [y0, y1) to the 8 bits of
 * p->final8 (ch channels a pixel) */
typedef struct band8 {
    pe *p;
    size_t ch;
} band8;

static int band_to_8bit(void *arg, int y0, int y1, const float *rgba)
{
    band8 *b = arg;
    size_t W = (size_t)b->p->p.width, npix = (size_t)(y1 - y0) * W;
    unsigned char *o = b->p->final8 + (size_t)y0 * W * b->ch;

    if (b->ch == 4)
        png_out_to_rgba8(o, rgba, npix);
    else
        png_out_to_rgb8(o, rgba, npix, b->p->p.background);
    return 0;
}

/* PE 0: the final image in the 8 bits a PNG holds (what: MSG_FR_RGB8
 * or MSG_FR_RGBA8), into p->final8, warped a band at a time: no float
 * frame (4 MB at 512^2) is held.  Done here, once, rather than by the
 * master: the message is 3-4 bytes a pixel instead of 16, which every
 * copy on the way (pack, socket, unpack) pays for. */
static int warp_to_8bit(pe *p, int frame, unsigned what, int w, int h,
                        int *format)
{
    size_t npix = (size_t)p->p.width * (size_t)p->p.height;
    band8 b;

    b.p = p;
    b.ch = what & MSG_FR_RGBA8 ? 4 : 3;
    if (p->final8_cap < npix * b.ch) {
        free(p->final8);
        p->final8_cap = 0;
        p->final8 = malloc(npix * b.ch);
        if (p->final8 == NULL)
            return fail(p, PE_ERR_NOMEM, "out of memory for a %zu-byte "
                        "image", npix * b.ch);
        p->final8_cap = npix * b.ch;
    }
    *format = b.ch == 4 ? MSG_IMG_RGBA8 : MSG_IMG_RGB8;
    if (vp_warp_bands(p->ctx, p->img, w, h, VP_BAND_ROWS, band_to_8bit,
                      &b) < 0)
        return fail(p, PE_ERR_RENDER, "frame %d: warp: %s", frame,
                    vp_error(p->ctx));
    return 0;
}

/* PE 0: warp the assembled intermediate image once and send the final
 * image with the frame's timing to the master, in the format what asks
 * for (MSG_FR_RGB8, MSG_FR_RGBA8, else float). */
static int warp_send(pe *p, int frame, unsigned what, int w, int h)
{
    msg_timing *t = &p->times[0];
    size_t fn = (size_t)p->p.width * (size_t)p->p.height * 4;
    msg_image mi;
    msg_buf room, *sb;
    size_t need;
    vp_stats st;
    int rc, i, format = MSG_IMG_FLOAT;
    double c0 = clk_cpu_ms();

    if (what & (MSG_FR_RGB8 | MSG_FR_RGBA8)) {
        if ((rc = warp_to_8bit(p, frame, what, w, h, &format)))
            return rc;
    } else {
        if (reserve(p, &p->final, &p->final_cap, fn))
            return PE_ERR_NOMEM;
        if (vp_warp(p->ctx, p->img, w, h, p->final) < 0)
            return fail(p, PE_ERR_RENDER, "frame %d: warp: %s", frame,
                        vp_error(p->ctx));
    }
    /* the warp alone, not the conversion to 8 bits */
    vp_stats_get(p->ctx, &st);
    t->warp_ms = st.warp_ms;
    memset(&mi, 0, sizeof mi);
    mi.format = format;
    reduce_times(p, &mi.tmax);
    mi.frame = frame;
    mi.width = p->p.width;
    mi.height = p->p.height;
    mi.t0 = *t;
    mi.imbalance = imbalance(p);
    /* what the master balances on measured time */
    mi.npes = p->c->size;
    for (i = 0; i < p->c->size; i++)
        mi.pe_ms[i] = p->times[i].balance_ms;
    mi.serial_ms = p->serial_ms;
    /* packed straight into the transport's room when it has one */
    need = msg_image_size(&mi);
    sb = msg_buf_into(&room, need ? comm_send_space(p->c, COMM_MASTER, need)
                                  : NULL, need, &p->sb);
    if (msg_pack_image(sb, &mi, mi.format == MSG_IMG_FLOAT
                       ? (const void *)p->final : p->final8))
        return fail(p, PE_ERR_NOMEM, "out of memory for the image message");
    rc = comm_send(p->c, COMM_MASTER, MSG_TAG_IMAGE, sb->p, sb->len);
    if (rc)
        return fail(p, PE_ERR_COMM, "frame %d: send image: %s", frame,
                    p->c->err);
    /* the other PEs render the next frame meanwhile: the balancer
     * counts it in PE 0's load (kd_move_cuts' fixed times) */
    p->serial_ms = dmax(0, clk_cpu_ms() - c0);
    return 0;
}

int pe_frame(pe *p, const void *buf, size_t len)
{
    char err[512];
    msg_frame f;
    msg_timing *t = &p->times[p->c->rank];
    vp_interm im;
    bswap_rect bbox;
    int order[MSG_MAX_PES], rc;
    double t0, c0;

    if (p->vol == NULL)
        return fail(p, PE_ERR_MSG, "frame message before the volume");
    if (msg_unpack_frame(&f, &p->p, buf, len, err, sizeof err))
        return fail(p, PE_ERR_MSG, "%s", err);
    if (vp_params_set(p->ctx, &p->p) < 0)
        return fail(p, PE_ERR_RENDER, "frame %d: %s", f.frame,
                    vp_error(p->ctx));
    if (f.what & MSG_FR_OWN) {
        int me = p->c->rank;
        if (f.nown != p->c->size)
            return fail(p, PE_ERR_MSG, "frame %d: %d boxes for %d PEs",
                        f.frame, f.nown, p->c->size);
        memcpy(p->own_lo, f.own_lo, sizeof p->own_lo);
        memcpy(p->own_hi, f.own_hi, sizeof p->own_hi);
        if (vp_brick_own(p->ctx, p->own_lo[me], p->own_hi[me]) < 0)
            return fail(p, PE_ERR_MSG, "frame %d: %s", f.frame,
                        vp_error(p->ctx));
    }
    /* a measuring frame before a re-split classifies one axis copy
     * only; the copies a later view needs are built when it does */
    vp_classify_axes_set(p->ctx, !(f.what & MSG_FR_CALIBRATE));
    memset(t, 0, sizeof *t);
    /* setup: from the master's send, or from the end of my frame before
     * if that came later (the master sends a frame before the image of
     * the one before is back: master.c, pipeline_finish), to here; one
     * host: same clock */
    t->setup_ms = dmax(0, (clk_real_s() - dmax(f.t_sent, p->t_free))
                          * 1e3);
    if (p->o.delay_ms > 0)
        usleep((useconds_t)p->o.delay_ms * 1000u);

    t0 = clk_mono_ms();
    c0 = clk_cpu_ms();
    if (vp_render_interm_keep(p->ctx, &im) < 0)
        return fail(p, PE_ERR_RENDER, "frame %d: %s", f.frame,
                    vp_error(p->ctx));
    t->render_ms = clk_mono_ms() - t0;
    fill_stats(p, t);
    /* this thread's CPU time, which other processes' load does not
     * stretch, less the classification (an axis copy's first use) */
    t->balance_ms = dmax(0, clk_cpu_ms() - c0 - t->classify_ms);
    if (f.what & MSG_FR_CALIBRATE) {
        /* the work of this brick for this view, without the
         * classification and unaffected by other processes' load */
        t0 = clk_cpu_ms();
        if (vp_render_interm_keep(p->ctx, &im) < 0)
            return fail(p, PE_ERR_RENDER, "frame %d: %s", f.frame,
                        vp_error(p->ctx));
        t->balance_ms = clk_cpu_ms() - t0;
    }

    /* my copy of the intermediate image, RGBA, zero outside the bbox
     * (one pass over the frame; a grey one is expanded in the bbox) */
    p->img_most = im.max_px;
    if (pe_image_reserve(p, im.w, im.h))
        return PE_ERR_NOMEM;
    if (vp_interm_copy(p->ctx, p->img, im.w, im.h) < 0)
        return fail(p, PE_ERR_RENDER, "frame %d: %s", f.frame,
                    vp_error(p->ctx));
    bbox.x0 = im.x0, bbox.y0 = im.y0, bbox.x1 = im.x1, bbox.y1 = im.y1;

    rc = brick_order(p, order);
    if (rc)
        return rc;
    rc = pe_composite(p, f.frame, order, im.w, im.h, &bbox);
    if (rc || p->c->rank != 0)
        return rc;
    /* every piece is in: the others are done with this frame, and what
     * they send for the next one cannot be taken for this one's */
    rc = ahead_take(p);
    if (rc)
        return rc;
    return warp_send(p, f.frame, f.what, im.w, im.h);
}

/* Act on a message that has been passed down the tree. */
static int act(pe *p, int tag, const void *buf, size_t len)
{
    char err[256];
    int rc;

    switch (tag) {
    case MSG_TAG_VOLUME:
        return pe_volume(p, buf, len);
    case MSG_TAG_FRAME:
        rc = pe_frame(p, buf, len);
        p->t_free = clk_real_s();
        return rc;
    case MSG_TAG_QUIT:
        if (msg_unpack_quit(buf, len, err, sizeof err))
            return fail(p, PE_ERR_MSG, "%s", err);
        return PE_QUIT;
    default:
        return fail(p, PE_ERR_MSG, "unexpected message tag %d ('%s') in "
                    "the event loop (expected volume, frame or quit)", tag,
                    msg_tag_name(tag));
    }
}

int pe_handle(pe *p, int tag, const void *buf, size_t len)
{
    int rc;

    rc = forward(p, tag, buf, len, &p->bcast_bytes);
    if (rc)
        return rc;
    return act(p, tag, buf, len);
}

int pe_ahead(const pe *p)
{
    return p->ahead;
}

int pe_handle_ahead(pe *p)
{
    unsigned char *b = p->cur_buf;
    size_t cap = p->cur_cap;

    if (!p->ahead)
        return fail(p, PE_ERR_MSG, "internal error: no message held "
                    "ahead");
    /* the held message moves to cur_buf, so that the frame it starts
     * can take the next one into ahead_buf */
    p->cur_buf = p->ahead_buf;
    p->cur_cap = p->ahead_cap;
    p->ahead_buf = b;
    p->ahead_cap = cap;
    p->ahead = 0;
    p->bcast_bytes = p->ahead_bytes;
    return act(p, p->ahead_tag, p->cur_buf, p->ahead_len);
}
