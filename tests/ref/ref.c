/*
 * ref.c: the reference ray caster (see ref.h for the model it computes).
 *
 * Deliberately simple: for each pixel, map the ray into voxel
 * coordinates, clip it against the cell box, march with fixed midpoint
 * steps, classify, shade and depth-cue every sample in double precision,
 * accumulate front to back.  Rows are split among a few threads; every
 * pixel is computed independently, so the image is the same whatever the
 * thread count.  Shares no code with volpack/ (only vp.h's plain types).
 */
#include "ref.h"

#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define REF_MAX_THREADS 8

/* Everything one render needs, shared read-only by the threads. */
struct ref_job {
    const vp_params *p;
    const ref_opts *o;
    size_t dim[3];
    double *vox;            /* OWNED: voxels as doubles, or NULL (field) */
    ref_field_fn fn;        /* field, or NULL (voxels) */
    void *user;             /* BORROWED: passed to fn */
    int need_grad;          /* gradient opacity or shading on */
    double inv[9];          /* eye -> framed world, linear, row-major */
    double inv_t[3];        /* framed world -> eye translation */
    double nrm[9];          /* world gradient -> eye normal (inv^T) */
    double gw[9];           /* voxel gradient -> world gradient (M^-T) */
    double vw[9];           /* world -> voxel, linear (M^-1) */
    double half[3];         /* (dim - 1) / 2 */
    double maxd;            /* E, the framing extent (max(dim) for I) */
    double pix;             /* eye units per pixel */
    double lights[VP_MAX_LIGHTS][3];    /* unit L, eye */
    double halves[VP_MAX_LIGHTS][3];    /* unit H, eye */
    double *out;            /* BORROWED: W*H*4 */
    int next_row;           /* next row to render (under lock) */
    pthread_mutex_t lock;
};

static void set_err(char *err, size_t errlen, const char *fmt, ...)
{
    va_list ap;
    if (!err || !errlen)
        return;
    va_start(ap, fmt);
    vsnprintf(err, errlen, fmt, ap);
    va_end(ap);
}

void ref_opts_default(ref_opts *o)
{
    memset(o, 0, sizeof *o);
    o->step = 0.25;
    o->xform[0] = o->xform[5] = o->xform[10] = 1.0;
}

void ref_identity(double m[16])
{
    int i;
    for (i = 0; i < 16; i++)
        m[i] = (i % 5 == 0) ? 1.0 : 0.0;
}

void ref_rotate(double m[16], int axis, double deg)
{
    double r[16], t[16], a = deg * (M_PI / 180.0), c, s;
    int i, j, k, u, v;

    ref_identity(r);
    /* exact values at multiples of 90 degrees, so axis views stay exact */
    if (fmod(deg, 90.0) == 0.0) {
        long q = ((long)(deg / 90.0) % 4 + 4) % 4;
        c = (q == 0) ? 1 : (q == 2) ? -1 : 0;
        s = (q == 1) ? 1 : (q == 3) ? -1 : 0;
    } else {
        c = cos(a);
        s = sin(a);
    }
    u = (axis + 1) % 3;
    v = (axis + 2) % 3;
    r[u * 4 + u] = c;
    r[u * 4 + v] = -s;
    r[v * 4 + u] = s;
    r[v * 4 + v] = c;
    for (i = 0; i < 4; i++)
        for (j = 0; j < 4; j++) {
            t[i * 4 + j] = 0;
            for (k = 0; k < 4; k++)
                t[i * 4 + j] += r[i * 4 + k] * m[k * 4 + j];
        }
    memcpy(m, t, sizeof t);
}

double ref_ramp_eval(const vp_ramp *r, double x)
{
    int i;
    if (r->n <= 0)
        return 0.0;
    if (x <= r->x[0])
        return r->y[0];
    if (x >= r->x[r->n - 1])
        return r->y[r->n - 1];
    for (i = 1; i < r->n; i++)
        if (x < r->x[i]) {
            double x0 = r->x[i - 1], x1 = r->x[i];
            double f = (x1 > x0) ? (x - x0) / (x1 - x0) : 1.0;
            return r->y[i - 1] + f * ((double)r->y[i] - r->y[i - 1]);
        }
    return r->y[r->n - 1];
}

static void color_eval(const vp_color_ramp *r, double x, double rgb[3])
{
    int i, c;
    if (r->n <= 0) {
        rgb[0] = rgb[1] = rgb[2] = 1.0;
        return;
    }
    if (x <= r->x[0]) {
        for (c = 0; c < 3; c++)
            rgb[c] = r->rgb[0][c];
        return;
    }
    for (i = 1; i < r->n; i++)
        if (x < r->x[i]) {
            double x0 = r->x[i - 1], x1 = r->x[i];
            double f = (x1 > x0) ? (x - x0) / (x1 - x0) : 1.0;
            for (c = 0; c < 3; c++)
                rgb[c] = r->rgb[i - 1][c] +
                         f * ((double)r->rgb[i][c] - r->rgb[i - 1][c]);
            return;
        }
    for (c = 0; c < 3; c++)
        rgb[c] = r->rgb[r->n - 1][c];
}

/* Voxel value with indices clamped into the volume. */
static double vox_at(const struct ref_job *j, long x, long y, long z)
{
    long nx = (long)j->dim[0], ny = (long)j->dim[1], nz = (long)j->dim[2];
    x = x < 0 ? 0 : x >= nx ? nx - 1 : x;
    y = y < 0 ? 0 : y >= ny ? ny - 1 : y;
    z = z < 0 ? 0 : z >= nz ? nz - 1 : z;
    return j->vox[((size_t)z * j->dim[1] + (size_t)y) * j->dim[0] +
                  (size_t)x];
}

/* Trilinear value (and gradient of central differences) at pos, voxel
 * coordinates, positions clamped to [0, dim-1]. */
static double grid_sample(const struct ref_job *j, const double pos[3],
                          double grad[3])
{
    long i0[3];
    double f[3], v = 0;
    int a, c;

    for (a = 0; a < 3; a++) {
        double q = pos[a], hi = (double)j->dim[a] - 1;
        q = q < 0 ? 0 : q > hi ? hi : q;
        i0[a] = (long)floor(q);
        if (i0[a] > (long)j->dim[a] - 2)
            i0[a] = (long)j->dim[a] - 2;
        if (i0[a] < 0)
            i0[a] = 0;
        f[a] = q - (double)i0[a];
        if (j->dim[a] == 1)
            f[a] = 0;
    }
    if (grad)
        grad[0] = grad[1] = grad[2] = 0;
    for (c = 0; c < 8; c++) {
        long x = i0[0] + (c & 1), y = i0[1] + ((c >> 1) & 1),
             z = i0[2] + ((c >> 2) & 1);
        double w = ((c & 1) ? f[0] : 1 - f[0]) *
                   (((c >> 1) & 1) ? f[1] : 1 - f[1]) *
                   (((c >> 2) & 1) ? f[2] : 1 - f[2]);
        if (w == 0)
            continue;
        v += w * vox_at(j, x, y, z);
        if (grad) {
            grad[0] += w * 0.5 * (vox_at(j, x + 1, y, z) -
                                  vox_at(j, x - 1, y, z));
            grad[1] += w * 0.5 * (vox_at(j, x, y + 1, z) -
                                  vox_at(j, x, y - 1, z));
            grad[2] += w * 0.5 * (vox_at(j, x, y, z + 1) -
                                  vox_at(j, x, y, z - 1));
        }
    }
    return v;
}

static void normalize3(double v[3])
{
    double l = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    if (l > 0) {
        v[0] /= l;
        v[1] /= l;
        v[2] /= l;
    }
}

/* Shade one sample: rgb from its classified colour and voxel gradient. */
static void shade(const struct ref_job *j, const double g[3], double rgb[3])
{
    const vp_params *p = j->p;
    double n[3], gl, diff[3] = {0, 0, 0}, spec[3] = {0, 0, 0};
    int l, c;

    /* eye-space normal: inverse transpose of voxel->eye maps gradients */
    for (c = 0; c < 3; c++)
        n[c] = -(j->nrm[c * 3] * g[0] + j->nrm[c * 3 + 1] * g[1] +
                 j->nrm[c * 3 + 2] * g[2]);
    gl = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    if (gl > 0 && isfinite(gl)) {
        for (c = 0; c < 3; c++)
            n[c] /= gl;
        for (l = 0; l < p->nlights; l++) {
            double nl = n[0] * j->lights[l][0] + n[1] * j->lights[l][1] +
                        n[2] * j->lights[l][2];
            double nh = n[0] * j->halves[l][0] + n[1] * j->halves[l][1] +
                        n[2] * j->halves[l][2];
            double sp;
            if (p->two_sided) {
                nl = fabs(nl);
                nh = fabs(nh);
            } else {
                nl = nl > 0 ? nl : 0;
                nh = nh > 0 ? nh : 0;
            }
            sp = (p->specular != 0 && nh > 0) ? pow(nh, p->shininess) : 0;
            for (c = 0; c < 3; c++) {
                diff[c] += nl * p->lights[l].rgb[c];
                spec[c] += sp * p->lights[l].rgb[c];
            }
        }
    }
    for (c = 0; c < 3; c++)
        rgb[c] = p->ambient + rgb[c] * p->diffuse * diff[c] +
                 p->specular * spec[c];
}

/* Cast the ray of pixel (col, row) into out[4]. */
static void cast(const struct ref_job *j, int col, int row, double out[4])
{
    const vp_params *p = j->p;
    const ref_opts *o = j->o;
    int W = p->width, H = p->height;
    double xe = (col + 0.5 - W / 2.0 - p->tx * W) * j->pix;
    double ye = (H / 2.0 - row - 0.5 - p->ty * W) * j->pix;
    double org[3], dir[3], dlen, t0 = -INFINITY, t1 = INFINITY;
    double acc[4] = {0, 0, 0, 0}, t;
    int a;

    /* ray in voxel coordinates: org at eye z = 0, dir = eye -z, through
     * framed world f, world w = E f + c and voxel = M^-1 (w - c) + half */
    {
        double fo[3], fd[3];
        for (a = 0; a < 3; a++) {
            fo[a] = (j->inv[a * 3] * (xe - j->inv_t[0]) +
                     j->inv[a * 3 + 1] * (ye - j->inv_t[1]) +
                     j->inv[a * 3 + 2] * (0 - j->inv_t[2])) * j->maxd;
            fd[a] = -j->inv[a * 3 + 2] * j->maxd;
        }
        /* fd: world lengths per eye unit along the ray */
        dlen = sqrt(fd[0] * fd[0] + fd[1] * fd[1] + fd[2] * fd[2]);
        for (a = 0; a < 3; a++) {
            org[a] = j->vw[a * 3] * fo[0] + j->vw[a * 3 + 1] * fo[1] +
                     j->vw[a * 3 + 2] * fo[2] + j->half[a];
            dir[a] = (j->vw[a * 3] * fd[0] + j->vw[a * 3 + 1] * fd[1] +
                      j->vw[a * 3 + 2] * fd[2]) / dlen;
        }
    }
    /* dlen = voxel lengths per eye unit; t in voxel lengths, z_eye = -t/dlen */
    for (a = 0; a < 3; a++) {
        double lo = -0.5, hi = (double)j->dim[a] - 0.5;
        if (dir[a] == 0) {
            if (org[a] < lo || org[a] > hi) {
                memset(out, 0, 4 * sizeof *out);
                return;
            }
        } else {
            double ta = (lo - org[a]) / dir[a], tb = (hi - org[a]) / dir[a];
            if (ta > tb) {
                double s = ta;
                ta = tb;
                tb = s;
            }
            t0 = ta > t0 ? ta : t0;
            t1 = tb < t1 ? tb : t1;
        }
    }
    for (t = t0; t1 > t0 && t < t1;) {
        double h = o->step, pos[3], g[3], v, alpha, rgb[3], as, tm;
        if (t + h >= t1 || t + h <= t)
            h = t1 - t;
        tm = t + 0.5 * h;
        t += h;
        for (a = 0; a < 3; a++)
            pos[a] = org[a] + tm * dir[a];
        if (j->fn)
            v = j->fn(j->user, pos, j->need_grad ? g : NULL);
        else
            v = grid_sample(j, pos, j->need_grad ? g : NULL);
        if (j->need_grad) {
            double t0g = g[0], t1g = g[1], t2g = g[2];
            for (a = 0; a < 3; a++)
                g[a] = j->gw[a * 3] * t0g + j->gw[a * 3 + 1] * t1g +
                       j->gw[a * 3 + 2] * t2g;
        }
        alpha = ref_ramp_eval(&p->opacity_scalar, v);
        if (p->opacity_gradient.n > 0 && alpha > 0)
            alpha *= ref_ramp_eval(&p->opacity_gradient,
                                   sqrt(g[0] * g[0] + g[1] * g[1] +
                                        g[2] * g[2]));
        if (alpha <= 0)
            continue;
        if (o->use_min_opacity && alpha <= p->min_opacity)
            continue;
        if (alpha > 1)
            alpha = 1;
        as = (alpha >= 1) ? 1.0 : -expm1(h * log1p(-alpha));
        color_eval(&p->color, v, rgb);
        if (p->shading)
            shade(j, g, rgb);
        if (p->depthcue) {
            double depth = 0.5 + tm / dlen;
            double T = p->dc_front * exp(-(double)p->dc_density * depth);
            for (a = 0; a < 3; a++)
                rgb[a] *= T;
        }
        for (a = 0; a < 3; a++)
            acc[a] += (1 - acc[3]) * as * rgb[a];
        acc[3] += (1 - acc[3]) * as;
        if (o->use_max_ray && acc[3] >= p->max_ray_opacity)
            break;
    }
    memcpy(out, acc, sizeof acc);
}

static void *worker(void *arg)
{
    struct ref_job *j = arg;
    int W = j->p->width, row, col;
    for (;;) {
        pthread_mutex_lock(&j->lock);
        row = j->next_row++;
        pthread_mutex_unlock(&j->lock);
        if (row >= j->p->height)
            break;
        for (col = 0; col < W; col++)
            cast(j, col, row, j->out + ((size_t)row * W + col) * 4);
    }
    return NULL;
}

static int check_ramp(const char *name, const float *x, int n, int need,
                      char *err, size_t errlen)
{
    int i;
    if (n < need || n > VP_MAX_RAMP) {
        set_err(err, errlen, "ref_render: bad value for '%s.n': %d "
                "(expected %d..%d)", name, n, need, VP_MAX_RAMP);
        return VP_ERR_BAD_VALUE;
    }
    for (i = 0; i < n; i++)
        if (!isfinite(x[i]) || (i > 0 && x[i] < x[i - 1])) {
            set_err(err, errlen, "ref_render: bad value for '%s.x[%d]': %g "
                    "(expected finite, not below x[%d])", name, i,
                    (double)x[i], i - 1);
            return VP_ERR_BAD_VALUE;
        }
    return 0;
}

/* Invert the 3x3 row-major matrix m into r; 0 or -1 when singular. */
static int invert3(const double m[9], double r[9])
{
    double d = m[0] * (m[4] * m[8] - m[5] * m[7]) -
               m[1] * (m[3] * m[8] - m[5] * m[6]) +
               m[2] * (m[3] * m[7] - m[4] * m[6]);
    double s = fabs(m[0]) + fabs(m[4]) + fabs(m[8]) + fabs(m[1]) +
               fabs(m[3]) + fabs(m[2]) + fabs(m[6]) + fabs(m[5]) + fabs(m[7]);
    if (!isfinite(d) || fabs(d) <= 1e-12 * s * s * s)
        return -1;
    r[0] = (m[4] * m[8] - m[5] * m[7]) / d;
    r[1] = (m[2] * m[7] - m[1] * m[8]) / d;
    r[2] = (m[1] * m[5] - m[2] * m[4]) / d;
    r[3] = (m[5] * m[6] - m[3] * m[8]) / d;
    r[4] = (m[0] * m[8] - m[2] * m[6]) / d;
    r[5] = (m[2] * m[3] - m[0] * m[5]) / d;
    r[6] = (m[3] * m[7] - m[4] * m[6]) / d;
    r[7] = (m[1] * m[6] - m[0] * m[7]) / d;
    r[8] = (m[0] * m[4] - m[1] * m[3]) / d;
    return 0;
}

static int run(double *rgba_out, const vp_params *p, struct ref_job *j,
               const ref_opts *o, char *err, size_t errlen)
{
    double lin[9];
    pthread_t th[REF_MAX_THREADS];
    int a, l, nth, started = 0, rc;

    if (!rgba_out || !p) {
        set_err(err, errlen, "ref_render: NULL image or parameters");
        return VP_ERR_BAD_VALUE;
    }
    if (!(o->step > 0) || !isfinite(o->step) || o->step > 1e6) {
        set_err(err, errlen, "ref_render: bad value for 'step': %g "
                "(expected > 0 voxel lengths)", o->step);
        return VP_ERR_BAD_VALUE;
    }
    if (p->width < 1 || p->width > 8192 || p->height < 1 ||
        p->height > 8192) {
        set_err(err, errlen, "ref_render: bad value for 'image': %dx%d "
                "(expected 1..8192 each)", p->width, p->height);
        return VP_ERR_BAD_VALUE;
    }
    if (!(p->zoom > 0) || !isfinite(p->zoom)) {
        set_err(err, errlen, "ref_render: bad value for 'zoom': %g "
                "(expected > 0)", p->zoom);
        return VP_ERR_BAD_VALUE;
    }
    for (a = 0; a < 3; a++)
        if (j->dim[a] < 1 || j->dim[a] > VP_MAX_DIM) {
            set_err(err, errlen, "ref_render: bad value for 'dim[%d]': %zu "
                    "(expected 1..%d)", a, j->dim[a], VP_MAX_DIM);
            return VP_ERR_BAD_VALUE;
        }
    if ((rc = check_ramp("opacity_scalar", p->opacity_scalar.x,
                         p->opacity_scalar.n, 1, err, errlen)) < 0 ||
        (rc = check_ramp("opacity_gradient", p->opacity_gradient.x,
                         p->opacity_gradient.n, 0, err, errlen)) < 0 ||
        (rc = check_ramp("color", p->color.x, p->color.n, 0, err,
                         errlen)) < 0)
        return rc;
    if (p->nlights < 0 || p->nlights > VP_MAX_LIGHTS) {
        set_err(err, errlen, "ref_render: bad value for 'nlights': %d "
                "(expected 0..%d)", p->nlights, VP_MAX_LIGHTS);
        return VP_ERR_BAD_VALUE;
    }
    for (a = 0; a < 3; a++) {
        int b;
        for (b = 0; b < 3; b++)
            lin[a * 3 + b] = p->view[a * 4 + b];
        j->inv_t[a] = p->view[a * 4 + 3];
    }
    if (invert3(lin, j->inv) < 0) {
        set_err(err, errlen, "ref_render: bad value for 'view': singular "
                "or non-finite matrix (expected invertible)");
        return VP_ERR_BAD_VALUE;
    }
    /* world gradient -> eye normal: (d world / d eye)^T = inv^T times
     * the positive scale maxd, which normalisation drops */
    for (a = 0; a < 3; a++) {
        int b;
        for (b = 0; b < 3; b++)
            j->nrm[a * 3 + b] = j->inv[b * 3 + a];
    }
    {
        /* the transform: M^-1 for rays, M^-T for gradients, E framing */
        double m[9];
        for (a = 0; a < 3; a++) {
            int b;
            for (b = 0; b < 3; b++)
                m[a * 3 + b] = o->xform[a * 4 + b];
        }
        for (a = 0; a < 12; a++)
            if (!isfinite(o->xform[a])) {
                set_err(err, errlen, "ref_render: bad value for "
                        "'xform[%d]': %g (expected finite)", a,
                        o->xform[a]);
                return VP_ERR_BAD_VALUE;
            }
        if (invert3(m, j->vw) < 0) {
            set_err(err, errlen, "ref_render: bad value for 'xform': "
                    "singular linear part (expected invertible)");
            return VP_ERR_BAD_VALUE;
        }
        for (a = 0; a < 3; a++) {
            int b;
            for (b = 0; b < 3; b++)
                j->gw[a * 3 + b] = j->vw[b * 3 + a];
        }
        j->maxd = 0;
        for (a = 0; a < 3; a++) {
            double e = 0;
            int b;
            for (b = 0; b < 3; b++)
                e += fabs(m[a * 3 + b]) * (double)j->dim[b];
            if (e > j->maxd)
                j->maxd = e;
            j->half[a] = ((double)j->dim[a] - 1) / 2.0;
        }
    }
    j->pix = 1.0 / (p->zoom * (p->width < p->height ? p->width : p->height));
    for (l = 0; l < p->nlights && l < VP_MAX_LIGHTS; l++) {
        for (a = 0; a < 3; a++)
            j->lights[l][a] = p->lights[l].dir[a];
        normalize3(j->lights[l]);
        for (a = 0; a < 3; a++)
            j->halves[l][a] = j->lights[l][a] + (a == 2 ? 1.0 : 0.0);
        normalize3(j->halves[l]);
    }
    j->need_grad = p->opacity_gradient.n > 0 || p->shading;
    j->p = p;
    j->o = o;
    j->out = rgba_out;
    j->next_row = 0;

    nth = o->threads;
    if (nth <= 0) {
        long n = sysconf(_SC_NPROCESSORS_ONLN);
        nth = n > 0 ? (int)n : 1;
    }
    if (nth > REF_MAX_THREADS)
        nth = REF_MAX_THREADS;
    if (nth > p->height)
        nth = p->height;
    if (pthread_mutex_init(&j->lock, NULL) != 0) {
        set_err(err, errlen, "ref_render: cannot create a mutex");
        return VP_ERR_NOMEM;
    }
    for (a = 1; a < nth; a++) {
        if (pthread_create(&th[a], NULL, worker, j) != 0)
            break;
        started++;
    }
    worker(j);      /* the calling thread works too */
    for (a = 1; a <= started; a++)
        pthread_join(th[a], NULL);
    pthread_mutex_destroy(&j->lock);
    return 0;
}

int ref_render_opts(double *rgba_out, const vp_params *p,
                    const void *voxels, int type, const size_t dim[3],
                    const ref_opts *o, char *err, size_t errlen)
{
    struct ref_job j;
    size_t n, i;
    int a, rc;

    memset(&j, 0, sizeof j);
    if (!voxels || !dim || !o) {
        set_err(err, errlen, "ref_render: NULL voxels, dims or options");
        return VP_ERR_BAD_VALUE;
    }
    for (a = 0; a < 3; a++) {
        if (dim[a] < 1 || dim[a] > VP_MAX_DIM) {
            set_err(err, errlen, "ref_render: bad value for 'dim[%d]': %zu "
                    "(expected 1..%d)", a, dim[a], VP_MAX_DIM);
            return VP_ERR_BAD_VALUE;
        }
        j.dim[a] = dim[a];
    }
    if (type != VP_TYPE_UINT8 && type != VP_TYPE_UINT16 &&
        type != VP_TYPE_FLOAT32) {
        set_err(err, errlen, "ref_render: bad value for 'type': %d "
                "(expected uint8, uint16 or float32)", type);
        return VP_ERR_BAD_VALUE;
    }
    n = dim[0] * dim[1] * dim[2];
    j.vox = malloc(n * sizeof *j.vox);
    if (!j.vox) {
        set_err(err, errlen, "ref_render: out of memory for %zu voxels", n);
        return VP_ERR_NOMEM;
    }
    for (i = 0; i < n; i++) {
        if (type == VP_TYPE_UINT8)
            j.vox[i] = ((const uint8_t *)voxels)[i];
        else if (type == VP_TYPE_UINT16)
            j.vox[i] = ((const uint16_t *)voxels)[i];
        else {
            j.vox[i] = ((const float *)voxels)[i];
            if (!isfinite(j.vox[i])) {
                set_err(err, errlen, "ref_render: bad voxel %zu: %g "
                        "(expected a finite float)", i, j.vox[i]);
                free(j.vox);
                return VP_ERR_DATA;
            }
        }
    }
    rc = run(rgba_out, p, &j, o, err, errlen);
    free(j.vox);
    return rc;
}

int ref_render(double *rgba_out, const vp_params *p, const void *voxels,
               int type, const size_t dim[3], double step, char *err,
               size_t errlen)
{
    ref_opts o;
    ref_opts_default(&o);
    o.step = step;
    return ref_render_opts(rgba_out, p, voxels, type, dim, &o, err, errlen);
}

int ref_render_field(double *rgba_out, const vp_params *p, ref_field_fn fn,
                     void *user, const size_t dim[3], const ref_opts *o,
                     char *err, size_t errlen)
{
    struct ref_job j;
    int a;

    memset(&j, 0, sizeof j);
    if (!fn || !dim || !o) {
        set_err(err, errlen, "ref_render_field: NULL field, dims or options");
        return VP_ERR_BAD_VALUE;
    }
    for (a = 0; a < 3; a++)
        j.dim[a] = dim[a];
    j.fn = fn;
    j.user = user;
    return run(rgba_out, p, &j, o, err, errlen);
}

size_t ref_image_compare(const float *img, const double *ref, size_t n_px,
                         double *rmse, double *max_abs, double *psnr)
{
    double se = 0, mx = 0, r;
    size_t i, bad = 0;

    for (i = 0; i < n_px * 4; i++) {
        double d;
        if (!isfinite(img[i])) {
            bad++;
            d = 1;
        } else {
            d = fabs((double)img[i] - ref[i]);
        }
        se += d * d;
        if (d > mx)
            mx = d;
    }
    r = n_px ? sqrt(se / (double)(n_px * 4)) : 0;
    if (rmse)
        *rmse = r;
    if (max_abs)
        *max_abs = mx;
    if (psnr)
        *psnr = r > 0 ? 20 * log10(1 / r) : 1000;
    return bad;
}
