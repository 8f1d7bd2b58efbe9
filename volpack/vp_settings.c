/*
 * vp_settings.c: the settings table (vp.h), one entry per field of
 * vp_params, and what is built on it: the defaults, the renderer's check
 * of a parameter set (vp_params_check, which vp_params_set runs) and the
 * helpers the scene parser and the message layer use to read, store and
 * range-check one setting.  A range written here is the only one: the
 * scene refuses at its line exactly what the renderer would refuse.
 */
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>

#include "vp.h"

#define FIELD(f) offsetof(vp_params, f), sizeof(((vp_params *)0)->f)

static const char *const mode_words[] = {"classified", "octree", "brute",
                                         "post", NULL};

/* The lights entry covers nlights and the lights after it (one field for
 * the table: a light count is meaningless without the lights). */
#define LIGHTS_SIZE \
    (offsetof(vp_params, lights) + sizeof(((vp_params *)0)->lights) \
     - offsetof(vp_params, nlights))

#define CL VP_STAGE_CLASSIFY
#define SH VP_STAGE_SHADE
#define VW VP_STAGE_VIEW

static const vp_setting table[] = {
    /* name, type, field, count, min, max, flags, default, words,
     * stages, part, vmin, vmax, effect, effect_needs; in the order of
     * the frame message's fields (view part first) */
    {"view", VP_SET_VIEW, FIELD(view), 16, 0, 0, 0, 0, NULL, VW | SH,
     VP_PART_VIEW, 0, 0, 0, 0},
    {"zoom", VP_SET_DOUBLE, FIELD(zoom), 1, 1e-6, 1e6, 0, 1, NULL, VW | SH,
     VP_PART_VIEW, 0, 0, 0, 0},
    {"tx", VP_SET_DOUBLE, FIELD(tx), 1, -1e6, 1e6, 0, 0, NULL, VW | SH,
     VP_PART_VIEW, 0, 0, 0, 0},
    {"ty", VP_SET_DOUBLE, FIELD(ty), 1, -1e6, 1e6, 0, 0, NULL, VW | SH,
     VP_PART_VIEW, 0, 0, 0, 0},
    {"width", VP_SET_INT, FIELD(width), 1, 1, 8192, 0, 256, NULL, VW | SH,
     VP_PART_VIEW, 0, 0, 0, 0},
    {"height", VP_SET_INT, FIELD(height), 1, 1, 8192, 0, 256, NULL,
     VW | SH, VP_PART_VIEW, 0, 0, 0, 0},
    {"background", VP_SET_FLOAT, FIELD(background), 3, 0, 1, 0, 0, NULL, 0,
     VP_PART_VIEW, 0, 0, 0, 0},
    {"opacity_scalar", VP_SET_RAMP, FIELD(opacity_scalar), 1, 2,
     VP_MAX_RAMP, 0, 0, NULL, CL, VP_PART_TF, 0, 1, 0, 0},
    {"opacity_gradient", VP_SET_RAMP, FIELD(opacity_gradient), 1, 0,
     VP_MAX_RAMP, 0, 0, NULL, CL, VP_PART_TF, 0, 1, VP_FX_GRADIENT_OPACITY,
     0},
    {"color", VP_SET_COLOR_RAMP, FIELD(color), 1, 0, VP_MAX_RAMP, 0, 0,
     NULL, CL, VP_PART_TF, 0, 1, VP_FX_COLOR, 0},
    {"min_opacity", VP_SET_FLOAT, FIELD(min_opacity), 1, 0, 1,
     VP_SET_MAX_OPEN, 0, NULL, CL, VP_PART_TF, 0, 0, 0, 0},
    {"max_ray_opacity", VP_SET_FLOAT, FIELD(max_ray_opacity), 1, 0, 1,
     VP_SET_MIN_OPEN, 1, NULL, 0, VP_PART_TF, 0, 0, 0, 0},
    /* turning shading on or off changes what is classified (normals) */
    {"shading", VP_SET_INT, FIELD(shading), 1, 0, 1, 0, 0, NULL, CL | SH,
     VP_PART_TF, 0, 0, VP_FX_SHADING, 0},
    {"ambient", VP_SET_FLOAT, FIELD(ambient), 1, 0, 100, 0, 0.1, NULL, SH,
     VP_PART_TF, 0, 0, 0, 0},
    {"diffuse", VP_SET_FLOAT, FIELD(diffuse), 1, 0, 100, 0, 0.4, NULL, SH,
     VP_PART_TF, 0, 0, 0, 0},
    {"specular", VP_SET_FLOAT, FIELD(specular), 1, 0, 100, 0, 0.5, NULL,
     SH, VP_PART_TF, 0, 0, VP_FX_SPECULAR, VP_FX_SHADING},
    {"shininess", VP_SET_FLOAT, FIELD(shininess), 1, 0, 1e4, 0, 10, NULL,
     SH, VP_PART_TF, 0, 0, 0, 0},
    {"two_sided", VP_SET_INT, FIELD(two_sided), 1, 0, 1, 0, 0, NULL, SH,
     VP_PART_TF, 0, 0, 0, 0},
    {"lights", VP_SET_LIGHTS, offsetof(vp_params, nlights), LIGHTS_SIZE, 1,
     0, VP_MAX_LIGHTS, 0, 0, NULL, SH, VP_PART_TF, 0, 1, 0, 0},
    {"depthcue", VP_SET_INT, FIELD(depthcue), 1, 0, 1, 0, 0, NULL, SH,
     VP_PART_TF, 0, 0, VP_FX_DEPTHCUE, 0},
    {"dc_front", VP_SET_FLOAT, FIELD(dc_front), 1, 0, 100, VP_SET_MIN_OPEN,
     1, NULL, SH, VP_PART_TF, 0, 0, 0, 0},
    {"dc_density", VP_SET_FLOAT, FIELD(dc_density), 1, 0, 100, 0, 0, NULL,
     SH, VP_PART_TF, 0, 0, 0, 0},
    /* the view's factorisation depends on the sampling */
    {"slices_per_voxel", VP_SET_INT, FIELD(slices_per_voxel), 1, 1, 4,
     VP_SET_POW2, 1, NULL, VW | SH, VP_PART_TF, 0, 0, 0, 0},
    {"image_scale", VP_SET_FLOAT, FIELD(image_scale), 1, 0.125, 16, 0, 1,
     NULL, VW | SH, VP_PART_TF, 0, 0, 0, 0},
    {"mode", VP_SET_INT, FIELD(mode), 1, 0, VP_MODE_COUNT - 1, 0,
     VP_MODE_CLASSIFIED, mode_words, 0, VP_PART_TF, 0, 0, 0, 0},
    /* a change of the refinement factor resets the volume in use
     * (vp__refine_update) */
    {"max_anisotropy", VP_SET_FLOAT, FIELD(max_anisotropy), 1, 0, 64, 0, 1.5,
     NULL, CL | SH | VW, VP_PART_TF, 0, 0, 0, 0},
};

#undef CL
#undef SH
#undef VW

const vp_setting *vp_settings(size_t *n)
{
    *n = sizeof table / sizeof table[0];
    return table;
}

const vp_setting *vp_setting_find(const char *name)
{
    size_t i;
    for (i = 0; i < sizeof table / sizeof table[0]; i++)
        if (strcmp(table[i].name, name) == 0)
            return &table[i];
    return NULL;
}

double vp_setting_get(const vp_setting *s, const vp_params *p, int i)
{
    const char *f = (const char *)p + s->offset;
    switch (s->type) {
    case VP_SET_INT: return ((const int *)f)[i];
    case VP_SET_FLOAT: return ((const float *)f)[i];
    case VP_SET_DOUBLE:
    case VP_SET_VIEW: return ((const double *)f)[i];
    default: return 0;
    }
}

void vp_setting_put(const vp_setting *s, vp_params *p, int i, double v)
{
    char *f = (char *)p + s->offset;
    switch (s->type) {
    case VP_SET_INT: ((int *)f)[i] = (int)v; break;
    case VP_SET_FLOAT: ((float *)f)[i] = (float)v; break;
    case VP_SET_DOUBLE:
    case VP_SET_VIEW: ((double *)f)[i] = v; break;
    default: break;
    }
}

void vp_setting_expect(const vp_setting *s, char *buf, size_t len)
{
    size_t used = 0;
    int i, n = 0;

    if (len == 0)
        return;
    buf[0] = '\0';
    if (s->words) {
        for (i = 0; s->words[i]; i++)
            n++;
        for (i = 0; i < n && used < len; i++)
            used += (size_t)snprintf(buf + used, len - used, "%s%s",
                                     i == 0 ? "" : i == n - 1 ? " or "
                                     : ", ", s->words[i]);
    } else if (s->flags & VP_SET_POW2) {
        double v;
        for (v = s->min; v <= s->max; v *= 2)
            n++;
        for (v = s->min, i = 0; v <= s->max && used < len; v *= 2, i++)
            used += (size_t)snprintf(buf + used, len - used, "%s%g",
                                     i == 0 ? "" : i == n - 1 ? " or "
                                     : ", ", v);
    } else if (s->flags & (VP_SET_MIN_OPEN | VP_SET_MAX_OPEN)) {
        snprintf(buf, len, "%c%g, %g%c",
                 s->flags & VP_SET_MIN_OPEN ? '(' : '[', s->min, s->max,
                 s->flags & VP_SET_MAX_OPEN ? ')' : ']');
    } else {
        snprintf(buf, len, "%g..%g", s->min, s->max);
    }
}

int vp_setting_check(const vp_setting *s, double v, char *err,
                     size_t errlen)
{
    char expect[128];
    int ok = isfinite(v) && v >= s->min && v <= s->max;

    if (ok && (s->flags & VP_SET_MIN_OPEN) && v == s->min)
        ok = 0;
    if (ok && (s->flags & VP_SET_MAX_OPEN) && v == s->max)
        ok = 0;
    if (ok && s->type == VP_SET_INT && v != floor(v)) {
        vp_setting_expect(s, expect, sizeof expect);
        snprintf(err, errlen, "bad value for '%s': %.9g (expected an "
                 "integer in %s)", s->name, v, expect);
        return VP_ERR_BAD_VALUE;
    }
    if (ok && (s->flags & VP_SET_POW2)) {
        double q = s->min;
        while (q < v)
            q *= 2;
        ok = q == v;
    }
    if (ok)
        return VP_OK;
    vp_setting_expect(s, expect, sizeof expect);
    snprintf(err, errlen, "bad value for '%s': %.9g (expected %s)", s->name,
             v, expect);
    return VP_ERR_BAD_VALUE;
}

void vp_params_default(vp_params *p)
{
    size_t i;
    int k;

    memset(p, 0, sizeof *p);
    for (i = 0; i < sizeof table / sizeof table[0]; i++)
        if (table[i].type <= VP_SET_DOUBLE)
            for (k = 0; k < table[i].count; k++)
                vp_setting_put(&table[i], p, k, table[i].def);
    p->opacity_scalar.n = 2;
    p->opacity_scalar.x[1] = 255.0f;
    p->opacity_scalar.y[1] = 1.0f;
    p->nlights = 1;
    p->lights[0].dir[2] = 1.0f;
    p->lights[0].rgb[0] = p->lights[0].rgb[1] = p->lights[0].rgb[2] = 1.0f;
    for (k = 0; k < 4; k++)
        p->view[k * 5] = 1.0;
}

/* ---- the effects ---- */

/* Whether s is on in p: a number not 0, a ramp with points, a colour
 * ramp that is not one constant grey. */
static int setting_on(const vp_setting *s, const vp_params *p)
{
    const void *f = (const char *)p + s->offset;
    int i, k;

    switch (s->type) {
    case VP_SET_RAMP:
        return ((const vp_ramp *)f)->n > 0;
    case VP_SET_COLOR_RAMP: {
        const vp_color_ramp *r = f;
        for (i = 0; i < r->n; i++)
            for (k = 0; k < 3; k++)
                if (r->rgb[i][k] != r->rgb[0][0])
                    return 1;
        return 0;
    }
    case VP_SET_INT:
    case VP_SET_FLOAT:
    case VP_SET_DOUBLE:
        for (k = 0; k < s->count; k++)
            if (vp_setting_get(s, p, k) != 0)
                return 1;
        return 0;
    default:
        return 0;
    }
}

unsigned vp_params_effects(const vp_params *p)
{
    unsigned on = 0, fx = 0;
    size_t i;

    for (i = 0; i < sizeof table / sizeof table[0]; i++)
        if (table[i].effect && setting_on(&table[i], p))
            on |= table[i].effect;
    for (i = 0; i < sizeof table / sizeof table[0]; i++)
        if ((on & table[i].effect)
            && (on & table[i].effect_needs) == table[i].effect_needs)
            fx |= table[i].effect;
    return fx;
}

/* ---- the check ---- */

static int check_count(const vp_setting *s, int n, char *err, size_t len)
{
    if (n >= s->min && n <= s->max && !(s->type == VP_SET_RAMP && n == 1))
        return VP_OK;
    snprintf(err, len, "bad value for '%s' count: %d (expected %s%g..%g)",
             s->name, n, s->type == VP_SET_RAMP && s->min == 0 ? "0 or "
             : "", s->type == VP_SET_RAMP && s->min < 2 ? 2 : s->min,
             s->max);
    return VP_ERR_BAD_VALUE;
}

static int check_ramp(const vp_setting *s, const vp_ramp *r, char *err,
                      size_t len)
{
    int i;
    if (check_count(s, r->n, err, len))
        return VP_ERR_BAD_VALUE;
    for (i = 0; i < r->n; i++) {
        if (!isfinite(r->x[i])
            || !(r->y[i] >= s->vmin && r->y[i] <= s->vmax)) {
            snprintf(err, len, "bad value for '%s' point %d: (%g, %g) "
                     "(expected finite x, y in %g..%g)", s->name, i,
                     (double)r->x[i], (double)r->y[i], s->vmin, s->vmax);
            return VP_ERR_BAD_VALUE;
        }
        if (i > 0 && !(r->x[i] > r->x[i - 1])) {
            snprintf(err, len, "bad value for '%s' point %d: x %g after %g "
                     "(expected increasing x)", s->name, i,
                     (double)r->x[i], (double)r->x[i - 1]);
            return VP_ERR_BAD_VALUE;
        }
    }
    return VP_OK;
}

static int check_color(const vp_setting *s, const vp_color_ramp *r,
                       char *err, size_t len)
{
    int i, c;
    if (check_count(s, r->n, err, len))
        return VP_ERR_BAD_VALUE;
    for (i = 0; i < r->n; i++) {
        if (!isfinite(r->x[i]) || (i > 0 && !(r->x[i] > r->x[i - 1]))) {
            snprintf(err, len, "bad value for '%s' point %d: x %g "
                     "(expected finite, increasing)", s->name, i,
                     (double)r->x[i]);
            return VP_ERR_BAD_VALUE;
        }
        for (c = 0; c < 3; c++)
            if (!(r->rgb[i][c] >= s->vmin && r->rgb[i][c] <= s->vmax)) {
                snprintf(err, len, "bad value for '%s' point %d: component "
                         "%g (expected %g..%g)", s->name, i,
                         (double)r->rgb[i][c], s->vmin, s->vmax);
                return VP_ERR_BAD_VALUE;
            }
    }
    return VP_OK;
}

static int check_lights(const vp_setting *s, const vp_params *p, char *err,
                        size_t len)
{
    int l, c;
    if (check_count(s, p->nlights, err, len))
        return VP_ERR_BAD_VALUE;
    for (l = 0; l < p->nlights; l++) {
        const vp_light *L = &p->lights[l];
        double n2 = (double)L->dir[0] * L->dir[0]
            + (double)L->dir[1] * L->dir[1] + (double)L->dir[2] * L->dir[2];
        if (!(n2 > 1e-20 && isfinite(n2))) {
            snprintf(err, len, "bad value for 'light %d' direction: (%g, "
                     "%g, %g) (expected a nonzero finite vector)", l,
                     (double)L->dir[0], (double)L->dir[1],
                     (double)L->dir[2]);
            return VP_ERR_BAD_VALUE;
        }
        for (c = 0; c < 3; c++)
            if (!(L->rgb[c] >= s->vmin && L->rgb[c] <= s->vmax)) {
                snprintf(err, len, "bad value for 'light %d' colour: %g "
                         "(expected %g..%g)", l, (double)L->rgb[c], s->vmin,
                         s->vmax);
                return VP_ERR_BAD_VALUE;
            }
    }
    return VP_OK;
}

static int check_view(const double *m, char *err, size_t len)
{
    double det;
    int i;
    for (i = 0; i < 16; i++)
        if (!isfinite(m[i])) {
            snprintf(err, len, "bad value for 'view[%d]': %g (expected "
                     "finite)", i, m[i]);
            return VP_ERR_BAD_VALUE;
        }
    det = m[0] * (m[5] * m[10] - m[6] * m[9])
        - m[1] * (m[4] * m[10] - m[6] * m[8])
        + m[2] * (m[4] * m[9] - m[5] * m[8]);
    if (!(fabs(det) > 1e-12)) {
        snprintf(err, len, "bad value for 'view': determinant %g (expected "
                 "a nonsingular matrix)", det);
        return VP_ERR_BAD_VALUE;
    }
    return VP_OK;
}

int vp_params_check(const vp_params *p, char *err, size_t errlen)
{
    size_t i;
    int k, rc = VP_OK;

    if (!p) {
        snprintf(err, errlen, "vp_params_check: null params");
        return VP_ERR_BAD_VALUE;
    }
    for (i = 0; i < sizeof table / sizeof table[0] && rc == VP_OK; i++) {
        const vp_setting *s = &table[i];
        const void *f = (const char *)p + s->offset;
        switch (s->type) {
        case VP_SET_RAMP:
            rc = check_ramp(s, f, err, errlen);
            break;
        case VP_SET_COLOR_RAMP:
            rc = check_color(s, f, err, errlen);
            break;
        case VP_SET_LIGHTS:
            rc = check_lights(s, p, err, errlen);
            break;
        case VP_SET_VIEW:
            rc = check_view(f, err, errlen);
            break;
        default:
            for (k = 0; k < s->count && rc == VP_OK; k++)
                rc = vp_setting_check(s, vp_setting_get(s, p, k), err,
                                      errlen);
            break;
        }
    }
    return rc;
}
