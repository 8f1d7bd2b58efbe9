/*
 * test_pe.c: one slave's frame (common/pe.c) without a pvmd.  P = 1..8
 * PEs run as threads over the in-process communicator (comm_loop.c),
 * each in the loop bin/slave runs (receive from the master or the tree
 * parent, pe_handle), on k-d bricks from common/kd.c; the test thread is
 * the master: it sends the volume, frames in every renderer mode and
 * quit, and receives PE 0's images.
 *
 * References and tolerances (float RGBA, premultiplied, values 0..1):
 *  - with max-ray-opacity 1 the image may not depend on P: every P is
 *    within 1e-5 per channel of P = 1 and of one renderer context holding
 *    the whole volume (what vprender renders).  Compositing in the shared
 *    sheared space and warping once leaves only float rounding of "over"
 *    in another association order (measured: at most 4.8e-7 on this scene);
 *  - with early ray termination m < 1 each PE stops at its own brick's
 *    opacity, so P moves a channel by at most 2 (1 - m) K, K = max(1,
 *    depth-cue front) (README, Accuracy);
 *  - errors come back as codes with a message: a PE given a volume
 *    message for another number of PEs, a frame before the volume, and
 *    the others when one PE fails in the middle of a frame.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "collect.h"
#include "comm.h"
#include "kd.h"
#include "msg.h"
#include "pe.h"
#include "png_out.h"
#include "tap.h"
#include "vp.h"

#define W 72
#define H 60
#define NFRAMES 6

static vp_volfile vf;
static unsigned char *voxels;       /* the whole volume, for kd and ref */

/* One frame's parameters: the mode and look each frame is rendered in. */
static void frame_params(vp_params *p, int k)
{
    static const float xs[] = { 0, 40, 120, 255 };
    static const float ys[] = { 0, 0, 0.6f, 0.9f };
    int i;

    vp_params_default(p);
    p->width = W;
    p->height = H;
    p->opacity_scalar.n = 4;
    for (i = 0; i < 4; i++) {
        p->opacity_scalar.x[i] = xs[i];
        p->opacity_scalar.y[i] = ys[i];
    }
    p->max_ray_opacity = 1.0f;
    vp_view_rotate(p->view, 1, 30.0 + 47.0 * k);
    vp_view_rotate(p->view, 0, 20.0 - 13.0 * k);
    switch (k) {
    case 0:
        p->mode = VP_MODE_CLASSIFIED;
        break;
    case 1:                 /* shaded, gradients across brick faces */
        p->mode = VP_MODE_CLASSIFIED;
        p->shading = 1;
        p->ambient = 0.25f, p->diffuse = 0.6f, p->specular = 0.3f;
        p->shininess = 12;
        break;
    case 2:
        p->mode = VP_MODE_OCTREE;
        p->slices_per_voxel = 2;
        break;
    case 3:
        p->mode = VP_MODE_BRUTE;
        p->depthcue = 1, p->dc_front = 1.4f, p->dc_density = 0.6f;
        break;
    case 4:
        p->mode = VP_MODE_POST;
        p->shading = 1;
        p->ambient = 0.3f, p->diffuse = 0.7f;
        break;
    default:                /* early ray termination: P may matter */
        p->mode = VP_MODE_CLASSIFIED;
        p->max_ray_opacity = 0.9f;
        p->depthcue = 1, p->dc_front = 1.4f, p->dc_density = 0.6f;
        break;
    }
}

/* messages PE 0 took ahead during a frame (pe_ahead) in the last run:
 * the test queues them all at once, so with P > 1 every one after the
 * first frame's should be */
static int aheads;

static int pe_main(comm *c, void *arg)
{
    pe p;
    void *buf;
    size_t len;
    int tag, rc;

    (void)arg;
    rc = pe_init(&p, c, NULL);
    while (rc == 0) {
        if (pe_ahead(&p)) {     /* PE 0 took it during the frame before */
            aheads++;           /* only PE 0's thread */
            rc = pe_handle_ahead(&p);
            continue;
        }
        rc = comm_recv_timed(c, c->rank == 0 ? COMM_MASTER
                             : collect_tree_parent(c->rank), COMM_ANY, -1,
                             &buf, &len, NULL, &tag);
        if (rc) {
            snprintf(p.err, sizeof p.err, "receive: %s", c->err);
            break;
        }
        rc = pe_handle(&p, tag, buf, len);
    }
    if (rc < 0)
        fprintf(stderr, "pe %d: error: %s\n", c->rank, p.err);
    pe_free(&p);
    return rc == PE_QUIT ? 0 : rc;
}

/* pe_main, except that rank fail_rank fails at once. */
static int fail_rank;
static int pe_main_failing(comm *c, void *arg)
{
    return c->rank == fail_rank ? -1 : pe_main(c, arg);
}

/* 1: the PEs hold their bricks plus a margin and every frame moves the
 * cuts inside it (kd_move_cuts on made-up times, MSG_FR_OWN). */
static int moved_cuts;
static int cuts_moved;          /* frames whose boxes left the split */

/* Render all frames with P PEs into img[k] (W*H*4 floats each). */
/* extra MSG_FR_* bits of every frame run_pes sends (MSG_FR_RGB8: the
 * images come back in 8 bits, copied to the start of img[k]) */
static unsigned extra_what;

static int run_pes(int P, float *img[NFRAMES], double *imbalance,
                   int (*fn)(comm *, void *))
{
    static size_t own_lo[MSG_MAX_PES][3], own_hi[MSG_MAX_PES][3];
    static size_t split_lo[MSG_MAX_PES][3];
    static msg_frame f;
    kd_grid *g;
    msg_volume *vol = calloc(1, sizeof *vol);
    comm_loop *lp = comm_loop_new(P);
    comm *m;
    msg_buf b;
    vp_params p;
    char err[256];
    int k, rc = -1;

    msg_buf_init(&b);
    frame_params(&p, 0);
    g = kd_grid_new(vf.dim, 2);
    if (vol == NULL || lp == NULL || g == NULL)
        goto out;
    {
        kd_tf tf;
        int a;
        tf.scalar = &p.opacity_scalar;
        tf.gradient = &p.opacity_gradient;
        tf.min_opacity = p.min_opacity;
        for (a = 0; a < 3; a++)
            tf.spacing[a] = vf.spacing[a];
        kd_grid_add_slab(g, 0, vf.dim[2], voxels, 0, vf.dim[2], vf.type,
                         &tf);
        if (kd_grid_prefix(g))
            goto out;
    }
    if (kd_split(g, P, vol->lo, vol->hi, NULL, imbalance, err, sizeof err))
        goto out;
    memcpy(own_lo, vol->lo, sizeof own_lo);
    memcpy(own_hi, vol->hi, sizeof own_hi);
    memcpy(split_lo, vol->lo, sizeof split_lo);
    if (moved_cuts) {
        int i, a;
        for (i = 0; i < P; i++)
            for (a = 0; a < 3; a++) {
                vol->lo[i][a] = own_lo[i][a] > 6 ? own_lo[i][a] - 6 : 0;
                vol->hi[i][a] = own_hi[i][a] + 6 < vf.dim[a]
                    ? own_hi[i][a] + 6 : vf.dim[a];
            }
    }
    vol->vf = vf;
    vol->nbricks = P;
    vol->ghost = 2;
    m = comm_loop_get(lp, COMM_MASTER);
    /* the mailboxes are unbounded: queue the whole run, then start */
    if (msg_pack_volume(&b, vol)
        || comm_send(m, 0, MSG_TAG_VOLUME, b.p, b.len))
        goto out;
    for (k = 0; k < NFRAMES; k++) {
        f.frame = k + 1;
        f.what = MSG_FR_VIEW | MSG_FR_TF | extra_what;
        if (moved_cuts) {
            double cost[MSG_MAX_PES];
            int i;
            for (i = 0; i < P; i++)
                cost[i] = 1 + (i + k) % 3;
            if (kd_move_cuts(g, P, (const size_t (*)[3])vol->lo,
                             (const size_t (*)[3])vol->hi, NULL, NULL,
                             own_lo, own_hi,
                             cost, NULL, 1.0, NULL, err, sizeof err))
                goto out;
            f.what |= MSG_FR_OWN;
            f.nown = P;
            cuts_moved += memcmp(own_lo, split_lo, sizeof own_lo) != 0;
            memcpy(f.own_lo, own_lo, sizeof f.own_lo);
            memcpy(f.own_hi, own_hi, sizeof f.own_hi);
        }
        frame_params(&p, k);
        if (msg_pack_frame(&b, &f, &p)
            || comm_send(m, 0, MSG_TAG_FRAME, b.p, b.len))
            goto out;
    }
    if (msg_pack_quit(&b) || comm_send(m, 0, MSG_TAG_QUIT, b.p, b.len))
        goto out;
    rc = comm_loop_run(lp, fn, NULL);
    for (k = 0; k < NFRAMES && rc == 0; k++) {
        msg_image mi;
        void *buf;
        size_t len;
        rc = comm_recv_timed(m, 0, MSG_TAG_IMAGE, 0, &buf, &len, NULL, NULL);
        if (rc == 0)
            rc = msg_unpack_image(&mi, buf, len, err, sizeof err);
        if (rc == 0 && (mi.frame != k + 1 || mi.width != W
                        || mi.height != H))
            rc = -1;
        if (rc == 0 && mi.format == MSG_IMG_RGB8)
            memcpy(img[k], mi.pix8, (size_t)W * H * 3);
        else if (rc == 0 && mi.format == MSG_IMG_FLOAT)
            memcpy(img[k], mi.rgba, (size_t)W * H * 16);
        else if (rc == 0)
            rc = -1;
    }
out:
    msg_buf_free(&b);
    kd_grid_free(g);
    comm_loop_free(lp);
    free(vol);
    return rc;
}

/* One renderer context holding the whole volume (vprender's frame). */
static int render_single(float *img[NFRAMES])
{
    vp_context *ctx = vp_context_new();
    vp_brick b;
    vp_params p;
    double x[12];
    int a, k, rc = ctx ? 0 : -1;

    memset(&b, 0, sizeof b);
    for (a = 0; a < 3; a++) {
        b.dim[a] = b.hi[a] = b.ghi[a] = vf.dim[a];
    }
    vp_volfile_xform(&vf, x);
    if (rc == 0)
        rc = vp_volume_set(ctx, &b, vf.type, voxels);
    if (rc == 0)
        rc = vp_volume_xform_set(ctx, x);
    for (k = 0; k < NFRAMES && rc == 0; k++) {
        frame_params(&p, k);
        rc = vp_params_set(ctx, &p);
        if (rc == 0)
            rc = vp_render(ctx, img[k]);
    }
    if (rc)
        fprintf(stderr, "single context: %s\n", ctx ? vp_error(ctx) : "");
    vp_context_free(ctx);
    return rc;
}

static double maxdiff(const float *a, const float *b)
{
    double d = 0;
    size_t i;

    for (i = 0; i < (size_t)W * H * 4; i++) {
        double e = fabs((double)a[i] - b[i]);
        if (e > d || e != e)
            d = e != e ? 1e9 : e;
    }
    return d;
}

static double coverage(const float *a)
{
    size_t i, n = 0;

    for (i = 0; i < (size_t)W * H; i++)
        n += a[i * 4 + 3] > 0.05f;
    return (double)n / (W * H);
}

/* Errors are returned, not exits. */
static void test_errors(void)
{
    comm_loop *lp = comm_loop_new(3);
    msg_volume *vol = calloc(1, sizeof *vol);
    msg_buf b;
    pe p;
    int rc;

    msg_buf_init(&b);
    vol->vf = vf;
    vol->nbricks = 2;
    vol->ghost = 2;
    vol->hi[0][0] = vol->hi[1][0] = vf.dim[0];
    vol->hi[0][1] = vol->hi[1][1] = vf.dim[1];
    vol->hi[0][2] = vol->lo[1][2] = vf.dim[2] / 2;
    vol->hi[1][2] = vf.dim[2];
    pe_init(&p, comm_loop_get(lp, 1), NULL);
    rc = pe_frame(&p, "x", 1);
    tap_ok(rc == PE_ERR_MSG && strstr(p.err, "before the volume"),
           "pe: a frame before the volume is refused: %s", p.err);
    msg_pack_volume(&b, vol);
    rc = pe_volume(&p, b.p, b.len);
    tap_ok(rc == PE_ERR_MSG && strcmp(p.err, "volume message: 2 bricks "
                                      "for 3 PEs") == 0,
           "pe: a volume for another number of PEs is refused: %s", p.err);
    msg_pack_quit(&b);
    rc = pe_handle(&p, MSG_TAG_PIECE, b.p, b.len);
    tap_ok(rc == PE_ERR_MSG && strstr(p.err, "unexpected message tag 7"),
           "pe: an unexpected tag is refused: %s", p.err);
    pe_free(&p);
    msg_buf_free(&b);
    comm_loop_free(lp);
    free(vol);
}

int main(void)
{
    static const size_t dim[3] = { 34, 30, 26 };
    const char *dir = tap_tmpdir("test_pe");
    char path[64], err[1200];
    float *ref[NFRAMES], *p1[NFRAMES], *img[NFRAMES];
    size_t lo[3] = { 0, 0, 0 };
    int P, k, ok;

    if (!dir)
        return tap_done();
    snprintf(path, sizeof path, "%s/phantom.nrrd", dir);
    voxels = malloc(dim[0] * dim[1] * dim[2]);
    ok = voxels != NULL
        && vp_gen_volume(voxels, VP_TYPE_UINT8, dim, VP_GEN_PHANTOM, err,
                         sizeof err) == 0
        && vp_nrrd_write(path, voxels, VP_TYPE_UINT8, dim, 0, err,
                         sizeof err) == 0
        && vp_volfile_open(&vf, path, err, sizeof err) == 0
        && vp_volfile_read(&vf, lo, dim, voxels, err, sizeof err) == 0;
    if (!ok) {
        tap_ok(0, "test volume: %s", err);
        return tap_done();
    }
    for (k = 0; k < NFRAMES; k++) {
        ref[k] = calloc((size_t)W * H, 16);
        p1[k] = calloc((size_t)W * H, 16);
        img[k] = calloc((size_t)W * H, 16);
    }
    test_errors();
    ok = render_single(ref) == 0;
    tap_ok(ok, "single context renders %d frames", NFRAMES);
    for (k = 0; k < NFRAMES; k++)
        tap_ok(coverage(ref[k]) > 0.1, "frame %d shows the phantom on "
               "%.0f%% of the image (> 10%%)", k + 1, coverage(ref[k]) * 100);
    for (P = 1; P <= 8; P++) {
        double imb = 0, dp1 = 0, dref = 0, dterm = 0;
        float *out[NFRAMES];
        int rc;

        for (k = 0; k < NFRAMES; k++)
            out[k] = P == 1 ? p1[k] : img[k];
        aheads = 0;
        rc = run_pes(P, out, &imb, pe_main);
        for (k = 0; k < NFRAMES - 1 && rc == 0; k++) {
            double a = maxdiff(out[k], p1[k]), b = maxdiff(out[k], ref[k]);
            dp1 = a > dp1 ? a : dp1;
            dref = b > dref ? b : dref;
        }
        if (rc == 0)
            dterm = maxdiff(out[NFRAMES - 1], p1[NFRAMES - 1]);
        tap_ok(rc == 0 && dp1 <= 1e-5 && dref <= 1e-5,
               "P=%d (k-d imbalance %.2f), modes classified, phong, "
               "octree, brute, post: max diff %.3g vs P=1, %.3g vs one "
               "context (<= 1e-5)", P, imb, dp1, dref);
        /* frames 2.. and the quit: NFRAMES messages */
        tap_ok(P == 1 ? aheads == 0 : aheads == NFRAMES, "P=%d: PE 0 "
               "passed %d of the master's messages on during the frame "
               "before (expected %d)", P, aheads, P == 1 ? 0 : NFRAMES);
        /* m = 0.9, K = 1.4 */
        tap_ok(rc == 0 && dterm <= 2 * (1 - 0.9) * 1.4 + 1e-5,
               "P=%d early termination m=0.9: max diff %.3g vs P=1 "
               "(<= 2 (1-m) K = 0.28)", P, dterm);
    }
    /* the cuts move every frame inside what the PEs hold: the same
     * bounds */
    moved_cuts = 1;
    for (P = 2; P <= 4; P++) {
        double imb = 0, dp1 = 0;
        int rc;
        cuts_moved = 0;
        rc = run_pes(P, img, &imb, pe_main);
        for (k = 0; k < NFRAMES - 1 && rc == 0; k++) {
            double a = maxdiff(img[k], p1[k]);
            dp1 = a > dp1 ? a : dp1;
        }
        tap_ok(rc == 0 && dp1 <= 1e-5 && cuts_moved > NFRAMES / 2,
               "P=%d, cuts moved in %d of %d frames inside a 6-voxel "
               "margin: max diff %.3g vs P=1 (<= 1e-5)", P, cuts_moved,
               NFRAMES, dp1);
    }
    moved_cuts = 0;
    {   /* PE 0 sends 8-bit RGB when asked: byte for byte what the
         * master would quantise from the float image of the same run
         * (png_out_to_rgb8 over the frame's background) */
        float *o8[NFRAMES];
        unsigned char *want = malloc((size_t)W * H * 3);
        double imb;
        int rc, same = want != NULL;
        vp_params fp;

        for (k = 0; k < NFRAMES; k++)
            o8[k] = calloc((size_t)W * H, 16);
        rc = run_pes(3, img, &imb, pe_main);
        extra_what = MSG_FR_RGB8;
        if (rc == 0)
            rc = run_pes(3, o8, &imb, pe_main);
        extra_what = 0;
        for (k = 0; k < NFRAMES && rc == 0 && same; k++) {
            frame_params(&fp, k);
            png_out_to_rgb8(want, img[k], (size_t)W * H, fp.background);
            same = o8[k] != NULL
                && memcmp(want, o8[k], (size_t)W * H * 3) == 0;
        }
        tap_ok(rc == 0 && same, "P=3, MSG_FR_RGB8: the 8-bit images equal "
               "the float images quantised as the master would (%d frames)",
               NFRAMES);
        for (k = 0; k < NFRAMES; k++)
            free(o8[k]);
        free(want);
    }
    {   /* a PE that dies mid-run ends the others' waits, no hang */
        double imb;
        fail_rank = 1;
        tap_ok(run_pes(4, img, &imb, pe_main_failing) != 0, "P=4 with PE 1 "
               "failing: the others return an error instead of waiting");
    }
    for (k = 0; k < NFRAMES; k++) {
        free(ref[k]);
        free(p1[k]);
        free(img[k]);
    }
    free(voxels);
    return tap_done();
}
