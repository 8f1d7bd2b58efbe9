/*
 * setup.c: the master's volume work before any voxel is rendered:
 * checking the volume file's header (so a bad file is reported before
 * anything is spawned), making its paths absolute (slaves run in another
 * working directory), and the k-d decomposition into one brick per PE,
 * balanced on the voxels the frame's transfer function makes
 * non-transparent, gradient opacity included (common/kd.c).  The master reads the file slab by
 * slab to count; it never sends voxels, each slave reads its own brick.
 */
#include <errno.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "master.h"

static int make_absolute(char *path, size_t cap, char *err, size_t errlen)
{
    char *abs = realpath(path, NULL);

    if (abs == NULL) {
        snprintf(err, errlen, "cannot open volume '%s': %s", path,
                 strerror(errno));
        return -1;
    }
    if (strlen(abs) >= cap) {
        snprintf(err, errlen, "volume path too long: '%s'", abs);
        free(abs);
        return -1;
    }
    snprintf(path, cap, "%s", abs);
    free(abs);
    return 0;
}

int setup_volfile(const scene *s, vp_volfile *vf, char *err, size_t errlen)
{
    int rc;

    if (!s->have_volume) {
        snprintf(err, errlen, "no volume set (expected a 'volume' line)");
        return -1;
    }
    rc = scene_volume_open(&s->vol, vf, err, errlen);
    if (rc < 0)
        return -1;
    if (make_absolute(vf->path, sizeof vf->path, err, errlen)
        || make_absolute(vf->datapath, sizeof vf->datapath, err, errlen))
        return -1;
    return 0;
}

/* Count the voxels of vf the scene shows (kd_tf: the renderer's test,
 * gradient opacity included) on a k-d grid, reading the file slab by
 * slab, each with the plane before and after it where the volume goes
 * on, so that its gradients are the whole volume's.  NULL with err. */
static kd_grid *count_grid(const scene *s, const vp_volfile *vf, char *err,
                           size_t errlen)
{
    size_t ts = vp_type_size(vf->type), plane, nz, z, lo[3], hi[3];
    kd_grid *g;
    kd_tf tf;
    void *buf;
    int a;

    g = kd_grid_new(vf->dim, 0);
    plane = vf->dim[0] * vf->dim[1] * ts;
    /* slabs of at most ~16 MiB (at least one plane) */
    nz = (16u << 20) / (plane ? plane : 1);
    if (nz < 1)
        nz = 1;
    buf = malloc((nz + 2) * plane);
    if (g == NULL || buf == NULL) {
        kd_grid_free(g);
        free(buf);
        snprintf(err, errlen, "out of memory for the k-d counts of '%s'",
                 vf->path);
        return NULL;
    }
    tf.scalar = &s->p.opacity_scalar;
    tf.gradient = &s->p.opacity_gradient;
    tf.min_opacity = s->p.min_opacity;
    for (a = 0; a < 3; a++)
        tf.spacing[a] = vf->spacing[a];
    for (z = 0; z < vf->dim[2]; z += nz) {
        size_t z1 = z + nz < vf->dim[2] ? z + nz : vf->dim[2];
        lo[0] = lo[1] = 0;
        lo[2] = z > 0 ? z - 1 : 0;
        hi[0] = vf->dim[0];
        hi[1] = vf->dim[1];
        hi[2] = z1 < vf->dim[2] ? z1 + 1 : z1;
        if (vp_volfile_read(vf, lo, hi, buf, err, errlen) < 0) {
            kd_grid_free(g);
            free(buf);
            return NULL;
        }
        kd_grid_add_slab(g, z, z1, buf, lo[2], hi[2], vf->type, &tf);
    }
    free(buf);
    /* box sums in O(1): the cut mover's (kd_move_cuts) */
    if (kd_grid_prefix(g)) {
        kd_grid_free(g);
        snprintf(err, errlen, "out of memory for the k-d sums of '%s'",
                 vf->path);
        return NULL;
    }
    return g;
}

static void report_bricks(const master *m, const char *why)
{
    int i, a, P = m->vol->nbricks;

    if (m->o.verbose) {
        for (i = 0; i < P; i++) {
            fprintf(stderr, "master: pe %d brick", i);
            for (a = 0; a < 3; a++)
                fprintf(stderr, " [%zu,%zu)", m->own_lo[i][a],
                        m->own_hi[i][a]);
            fprintf(stderr, " %llu non-empty voxels\n",
                    (unsigned long long)m->counts[i]);
        }
    }
    if (!m->o.quiet)
        fprintf(stderr, "master: %s%d bricks of '%s', load imbalance %.3f "
                "(max/mean non-empty voxels)\n", why, P, m->vol->vf.path,
                m->imbalance);
}

int setup_bricks(master *m, const scene *s, const vp_volfile *vf,
                 char *err, size_t errlen)
{
    kd_grid *g;
    int rc, P = m->o.npes;

    if (m->vol == NULL) {
        m->vol = calloc(1, sizeof *m->vol);
        if (m->vol == NULL) {
            snprintf(err, errlen, "out of memory");
            return -1;
        }
    }
    g = count_grid(s, vf, err, errlen);
    if (g == NULL)
        return -1;
    rc = kd_split(g, P, m->vol->lo, m->vol->hi, m->counts, &m->imbalance,
                  err, errlen);
    if (rc) {
        kd_grid_free(g);
        return -1;
    }
    kd_grid_free(m->grid);
    m->grid = g;        /* kept for balancing on measured time */
    m->vol->vf = *vf;
    m->vol->nbricks = P;
    setup_hold(m);
    /* 2, not 1: a sample between the last owned voxel and the ghost
     * voxel is shaded with the ghost voxel's gradient, whose central
     * difference needs the voxel beyond it (measured: ghost 1 differs by
     * up to 21/255 from one process with phong shading at P = 2) */
    m->vol->ghost = 2;
    report_bricks(m, "");
    return 0;
}

int setup_rebalance(master *m, const scene *s, int *redo, char *err,
                    size_t errlen)
{
    kd_grid *g;
    uint64_t mx = 0, sum = 0, c;
    double imb;
    int i, P = m->vol->nbricks;

    *redo = 0;
    g = count_grid(s, &m->vol->vf, err, errlen);
    if (g == NULL)
        return -1;
    /* the current bricks under the new transfer function */
    for (i = 0; i < P; i++) {
        c = kd_grid_sum(g, m->own_lo[i], m->own_hi[i]);
        sum += c;
        if (c > mx)
            mx = c;
    }
    imb = sum ? (double)mx * P / (double)sum : 1.0;
    if (imb > 1 + m->o.rebalance / 100.0) {
        static size_t lo[MSG_MAX_PES][3], hi[MSG_MAX_PES][3];
        static uint64_t cnt[MSG_MAX_PES];
        double imb2;

        if (kd_split(g, P, lo, hi, cnt, &imb2, err, errlen)) {
            kd_grid_free(g);
            return -1;
        }
        /* re-reading bricks costs I/O: only for a real improvement */
        if (imb2 < 0.95 * imb) {
            memcpy(m->vol->lo, lo, sizeof lo);
            memcpy(m->vol->hi, hi, sizeof hi);
            setup_hold(m);
            memcpy(m->counts, cnt, sizeof cnt);
            m->imbalance = imb2;
            kd_grid_free(m->grid);
            m->grid = g;
            g = NULL;
            *redo = 1;
            if (!m->o.quiet)
                fprintf(stderr, "master: frame %d: the new transfer "
                        "function leaves the bricks %.3f out of balance; "
                        "re-splitting\n", m->frame + 1, imb);
            report_bricks(m, "re-split: ");
        }
    }
    kd_grid_free(g);
    return 0;
}

int setup_balance_time(master *m, const double *pe_ms, int *redo,
                       char *err, size_t errlen)
{
    static size_t lo[MSG_MAX_PES][3], hi[MSG_MAX_PES][3];
    int i, P = m->vol->nbricks;
    double mx = 0, sum = 0, imb, pred;
    kd_grid *w;

    *redo = 0;
    for (i = 0; i < P; i++) {
        sum += pe_ms[i];
        if (pe_ms[i] > mx)
            mx = pe_ms[i];
    }
    imb = sum > 0 ? mx * P / sum : 1.0;
    if (P < 2 || m->grid == NULL || imb <= 1 + m->o.balance_time / 100.0)
        return 0;
    /* a copy of the counts, re-weighed by each brick's time per count */
    w = kd_grid_new(m->grid->dim, m->grid->cell);
    if (w == NULL) {
        snprintf(err, errlen, "out of memory for the k-d weights");
        return -1;
    }
    memcpy(w->count, m->grid->count, m->grid->g[0] * m->grid->g[1]
                                         * m->grid->g[2] * sizeof *w->count);
    if (kd_grid_weigh(w, P, (const size_t (*)[3])m->own_lo,
                      (const size_t (*)[3])m->own_hi, pe_ms, err, errlen)
        || kd_split(w, P, lo, hi, NULL, &pred, err, errlen)) {
        kd_grid_free(w);
        return -1;
    }
    kd_grid_free(w);
    /* re-reading and reclassifying the bricks pays for itself only if
     * the frames get faster by a margin */
    if (pred > 0.97 * imb) {
        if (!m->o.quiet)
            fprintf(stderr, "master: measured render times %.3f out of "
                    "balance (max/mean); a re-split predicts %.3f: kept\n",
                    imb, pred);
        return 0;
    }
    memcpy(m->vol->lo, lo, sizeof lo);
    memcpy(m->vol->hi, hi, sizeof hi);
    setup_hold(m);
    for (i = 0; i < P; i++)
        m->counts[i] = kd_grid_sum(m->grid, lo[i], hi[i]);
    {
        uint64_t cmx = 0, csum = 0;
        for (i = 0; i < P; i++) {
            csum += m->counts[i];
            if (m->counts[i] > cmx)
                cmx = m->counts[i];
        }
        m->imbalance = csum ? (double)cmx * P / (double)csum : 1.0;
    }
    *redo = 1;
    if (!m->o.quiet)
        fprintf(stderr, "master: measured render times %.3f out of balance "
                "(max/mean); re-split on measured time, predicted %.3f\n",
                imb, pred);
    report_bricks(m, "re-split on measured time: ");
    return 0;
}

void setup_hold(master *m)
{
    int i, a, P = m->vol->nbricks;

    memcpy(m->own_lo, m->vol->lo, sizeof m->own_lo);
    memcpy(m->own_hi, m->vol->hi, sizeof m->own_hi);
    memcpy(m->split_lo, m->vol->lo, sizeof m->split_lo);
    memcpy(m->split_hi, m->vol->hi, sizeof m->split_hi);
    m->own_send = 1;
    /* new bricks: what was learnt on the old ones does not hold */
    memset(m->key_set, 0, sizeof m->key_set);
    vp_volfile_xform(&m->vol->vf, m->xf);
    if (P < 2 || m->o.balance_margin <= 0 || m->grid == NULL)
        return;
    for (a = 0; a < 3; a++) {
        size_t dim = m->vol->vf.dim[a], cell = m->grid->cell;
        /* cell-aligned, as the cuts are */
        size_t mg = (dim * (size_t)m->o.balance_margin / 100 + cell - 1)
                    / cell * cell;
        for (i = 0; i < P; i++) {
            size_t *lo = &m->vol->lo[i][a], *hi = &m->vol->hi[i][a];
            *lo = *lo > mg ? *lo - mg : 0;
            *hi = *hi + mg < dim ? *hi + mg : dim;
        }
    }
}

/* --verbose: the boxes of P PEs, " pe i [x0,x1)x[y0,y1)x[z0,z1)" each,
 * and the end of the line */
static void print_boxes(const size_t (*lo)[3], const size_t (*hi)[3],
                        int P)
{
    int i;

    for (i = 0; i < P; i++)
        fprintf(stderr, " pe %d [%zu,%zu)x[%zu,%zu)x[%zu,%zu)", i,
                lo[i][0], hi[i][0], lo[i][1], hi[i][1], lo[i][2], hi[i][2]);
    fprintf(stderr, "\n");
}

int setup_view_cuts(master *m, const vp_params *p)
{
    int k = kd_view_key(p->view, m->xf), P = m->o.npes, use;
    size_t (*lo)[3] = m->split_lo, (*hi)[3] = m->split_hi;

    if (k < 0 || P < 2 || m->o.balance_margin <= 0 || m->grid == NULL)
        return k;
    /* a key not seen yet takes the other side's cuts along the same
     * axis (the slices run the same way; an orbit around y alternates
     * +z, +x, -z, -x), else the split as made */
    use = m->key_set[k] ? k : k ^ 1;
    if (m->key_set[use]) {
        lo = m->key_lo[use];
        hi = m->key_hi[use];
    }
    if (memcmp(lo, m->own_lo, (size_t)P * sizeof *lo) != 0
        || memcmp(hi, m->own_hi, (size_t)P * sizeof *hi) != 0) {
        memcpy(m->own_lo, lo, (size_t)P * sizeof *lo);
        memcpy(m->own_hi, hi, (size_t)P * sizeof *hi);
        m->own_send = 1;
    }
    if (m->o.verbose) {
        fprintf(stderr, "master: frame %d: view key %d, sent with the cuts "
                "of %s:", m->frame, k, m->key_set[use] ? use == k
                ? "its key" : "the other side" : "the split");
        print_boxes((const size_t (*)[3])m->own_lo,
                    (const size_t (*)[3])m->own_hi, P);
    }
    return k;
}

int setup_move_cuts(master *m, const msg_image *img, char *err,
                    size_t errlen)
{
    static size_t lo[MSG_MAX_PES][3], hi[MSG_MAX_PES][3];
    double sum = 0, mx = 0, pred, step, extra[MSG_MAX_PES], load;
    int i, P = m->o.npes, k = m->recv_key;

    if (P < 2 || m->o.balance_margin <= 0 || m->grid == NULL || k < 0
        || img->npes != P || (img->tmax.rebuilt & VP_BUILT_CLASSIFIED))
        return 0;
    /* PE 0 renders the next frame only after its warp and image send,
     * while the others start at once: that is part of its load */
    memset(extra, 0, (size_t)P * sizeof *extra);
    extra[0] = img->serial_ms;
    for (i = 0; i < P; i++) {
        load = img->pe_ms[i] + extra[i];
        sum += load;
        if (load > mx)
            mx = load;
    }
    if (!(sum > 0))
        return 0;
    /* the cuts learnt for this view key; at its first frame, the ones
     * that frame was rendered with */
    if (m->key_set[k]) {
        memcpy(lo, m->key_lo[k], (size_t)P * sizeof *lo);
        memcpy(hi, m->key_hi[k], (size_t)P * sizeof *hi);
    } else {
        memcpy(lo, m->recv_lo, (size_t)P * sizeof *lo);
        memcpy(hi, m->recv_hi, (size_t)P * sizeof *hi);
    }
    /* half a step: a frame's times are noisy and the next view differs;
     * an eighth when one PE took more than 1.5x the mean (the first
     * render on a new axis copy pays its first touches: on the 2x orbit
     * 12.9 ms against 4.5) */
    step = mx * P / sum > 1.5 ? 0.125 : 0.5;
    /* the times measured the boxes that frame was sent with; the frame
     * in flight may have been sent with cuts moved since */
    if (kd_move_cuts(m->grid, P, (const size_t (*)[3])m->vol->lo,
                     (const size_t (*)[3])m->vol->hi,
                     (const size_t (*)[3])m->recv_lo,
                     (const size_t (*)[3])m->recv_hi, lo, hi, img->pe_ms,
                     extra, step, &pred, err, errlen))
        return -1;
    memcpy(m->key_lo[k], lo, (size_t)P * sizeof *lo);
    memcpy(m->key_hi[k], hi, (size_t)P * sizeof *hi);
    m->key_set[k] = 1;
    if (m->o.verbose) {
        fprintf(stderr, "master: frame %d (view key %d): render times",
                img->frame, k);
        for (i = 0; i < P; i++)
            fprintf(stderr, " %.2f", img->pe_ms[i]);
        fprintf(stderr, " ms, pe 0 serial %.2f ms; cuts for the key, "
                "predicted %.3f:", img->serial_ms, pred);
        print_boxes((const size_t (*)[3])lo, (const size_t (*)[3])hi, P);
    }
    return 0;
}
