/*
 * scene.c: parser of the scene language (see scene.h for the grammar).
 *
 * One line at a time: tokenise, look the command up in a table, parse and
 * range-check its arguments into a scratch copy of the state, and only
 * commit the copy when the whole line is valid, so an error leaves the
 * state as it was.  Library code: never prints, never exits.
 */
#include "scene.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MAX_TOK 512

struct line_ctx {
    scene *s;               /* scratch state being modified */
    const char *file;
    int line;
    const char *cmd;        /* command name, for messages */
    int ntok;
    char *tok[MAX_TOK];
};

static int fail(struct line_ctx *c, const char *fmt, ...)
{
    char what[600];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(what, sizeof what, fmt, ap);
    va_end(ap);
    snprintf(c->s->err, sizeof c->s->err, "%s:%d: '%s': %s",
             c->file ? c->file : "-", c->line, c->cmd, what);
    return -1;
}

/* Parse token i as a finite number in [lo, hi]; name says what it is. */
static int num(struct line_ctx *c, int i, double lo, double hi,
               const char *name, double *out)
{
    char *end;
    double v;
    if (i >= c->ntok)
        return fail(c, "missing %s (expected a number in %g..%g)", name, lo,
                    hi);
    errno = 0;
    v = strtod(c->tok[i], &end);
    if (end == c->tok[i] || *end != '\0' || errno == ERANGE || !isfinite(v))
        return fail(c, "bad %s '%s' (expected a number in %g..%g)", name,
                    c->tok[i], lo, hi);
    if (v < lo || v > hi)
        return fail(c, "%s %s out of range (expected %g..%g)", name,
                    c->tok[i], lo, hi);
    *out = v;
    return 0;
}

static int integer(struct line_ctx *c, int i, long lo, long hi,
                   const char *name, long *out)
{
    char *end;
    long v;
    if (i >= c->ntok)
        return fail(c, "missing %s (expected an integer in %ld..%ld)", name,
                    lo, hi);
    errno = 0;
    v = strtol(c->tok[i], &end, 10);
    if (end == c->tok[i] || *end != '\0' || errno == ERANGE)
        return fail(c, "bad %s '%s' (expected an integer in %ld..%ld)", name,
                    c->tok[i], lo, hi);
    if (v < lo || v > hi)
        return fail(c, "%s %ld out of range (expected %ld..%ld)", name, v, lo,
                    hi);
    *out = v;
    return 0;
}

static int nargs(struct line_ctx *c, int min, int max, const char *usage)
{
    int n = c->ntok - 1;
    if (n < min || n > max)
        return fail(c, "%d argument%s (expected %s)", n, n == 1 ? "" : "s",
                    usage);
    return 0;
}

static int is(const char *a, const char *b)
{
    return strcmp(a, b) == 0;
}

/* Store v as value k of the setting name (an entry of the renderer's
 * settings table, vp.h), refusing what the table refuses.  word and tok
 * are the grammar's name of the word and the text it came from; when v
 * is not the word's own value (scale multiplies, translate adds) the
 * message says what the word would make the setting. */
static int set_value(struct line_ctx *c, const char *word, const char *tok,
                     const char *name, int k, double v)
{
    const vp_setting *s = vp_setting_find(name);
    char why[256], expect[128];

    if (s == NULL)
        return fail(c, "no setting '%s'", name);
    if (vp_setting_check(s, v, why, sizeof why) != 0) {
        vp_setting_expect(s, expect, sizeof expect);
        if (s->type == VP_SET_INT && v != floor(v))
            return fail(c, "%s %s out of range for '%s' (expected an "
                           "integer in %s)", word, tok, name, expect);
        if (strtod(tok, NULL) != v)
            return fail(c, "%s %s makes '%s' %.9g, out of range (expected "
                           "%s)", word, tok, name, v, expect);
        return fail(c, "%s %s out of range for '%s' (expected %s)", word,
                    tok, name, expect);
    }
    vp_setting_put(s, &c->s->p, k, v);
    return 0;
}

/* Parse token i (the grammar's word) as a number for the setting name:
 * 0 with *v, or -1 naming the word, the setting and its valid range. */
static int word_num(struct line_ctx *c, int i, const char *word,
                    const char *name, double *v)
{
    const vp_setting *s = vp_setting_find(name);
    char expect[128], *end;

    if (s == NULL)
        return fail(c, "no setting '%s'", name);
    vp_setting_expect(s, expect, sizeof expect);
    if (i >= c->ntok)
        return fail(c, "missing %s for '%s' (expected %s)", word, name,
                    expect);
    errno = 0;
    *v = strtod(c->tok[i], &end);
    if (end == c->tok[i] || *end != '\0' || errno == ERANGE || !isfinite(*v))
        return fail(c, "bad %s '%s' for '%s' (expected %s)", word,
                    c->tok[i], name, expect);
    return 0;
}

/* Token i is the word for value k of the setting name. */
static int set_word(struct line_ctx *c, int i, const char *word,
                    const char *name, int k)
{
    double v;
    if (word_num(c, i, word, name, &v) < 0)
        return -1;
    return set_value(c, word, c->tok[i], name, k, v);
}

/* Token i as a point's value (opacity or colour component) of the
 * compound setting s, in the table's vmin..vmax. */
static int point_num(struct line_ctx *c, int i, const vp_setting *s,
                     const char *word, double *out)
{
    char *end;

    if (i >= c->ntok)
        return fail(c, "missing %s for '%s' (expected %g..%g)", word,
                    s->name, s->vmin, s->vmax);
    errno = 0;
    *out = strtod(c->tok[i], &end);
    if (end == c->tok[i] || *end != '\0' || errno == ERANGE
        || !isfinite(*out))
        return fail(c, "bad %s '%s' for '%s' (expected a number in "
                       "%g..%g)", word, c->tok[i], s->name, s->vmin,
                    s->vmax);
    if (!(*out >= s->vmin && *out <= s->vmax))
        return fail(c, "%s %s out of range for '%s' (expected %g..%g)", word,
                    c->tok[i], s->name, s->vmin, s->vmax);
    return 0;
}

/* ---- matrices (row-major 4x4) ---- */

/* ---- commands ---- */

/* A ramp for the setting name (its point count and opacity range from
 * the settings table); what names the x words (V, G). */
static int parse_ramp(struct line_ctx *c, int first, const char *name,
                      const char *what, double xmax)
{
    const vp_setting *set = vp_setting_find(name);
    vp_ramp *r = (vp_ramp *)((char *)&c->s->p + set->offset);
    int n = c->ntok - first, i;
    if (n < 4 || n % 2 != 0)
        return fail(c, "%d values (expected pairs %s0 A0 %s1 A1 ..., at "
                       "least 2 pairs)", n, what, what);
    if (n / 2 > set->max)
        return fail(c, "%d points (expected at most %g)", n / 2, set->max);
    r->n = n / 2;
    for (i = 0; i < r->n; i++) {
        double x, y;
        char word[32];
        snprintf(word, sizeof word, "%s%d", what, i);
        if (num(c, first + 2 * i, -xmax, xmax, word, &x) < 0)
            return -1;
        snprintf(word, sizeof word, "A%d", i);
        if (point_num(c, first + 2 * i + 1, set, word, &y) < 0)
            return -1;
        if (i > 0 && !(x > r->x[i - 1]))
            return fail(c, "ramp out of order: %s%d = %s after %g "
                           "(expected increasing values)", what, i,
                        c->tok[first + 2 * i], (double)r->x[i - 1]);
        r->x[i] = (float)x;
        r->y[i] = (float)y;
    }
    return 0;
}

static int cmd_volume(struct line_ctx *c)
{
    scene *s = c->s;
    scene_volume v;
    const char *path;
    memset(&v, 0, sizeof v);
    if (c->ntok < 2)
        return fail(c, "missing PATH (expected 'volume PATH' or 'volume "
                       "PATH raw NX NY NZ TYPE [le|be] [SKIP]')");
    path = c->tok[1];
    if (path[0] == '/' || !s->dir[0]) {
        if (strlen(path) >= sizeof v.path)
            return fail(c, "path too long");
        snprintf(v.path, sizeof v.path, "%s", path);
    } else {
        size_t ld = strlen(s->dir), lp = strlen(path);
        if (ld + lp + 2 > sizeof v.path)
            return fail(c, "path too long");
        memcpy(v.path, s->dir, ld);
        v.path[ld] = '/';
        memcpy(v.path + ld + 1, path, lp + 1);
    }
    if (c->ntok == 2) {
        v.raw = 0;
    } else {
        long d = 0;
        int i;
        const char *t;
        if (!is(c->tok[2], "raw"))
            return fail(c, "unknown format '%s' (expected 'raw' or nothing)",
                        c->tok[2]);
        if (nargs(c, 6, 8, "PATH raw NX NY NZ TYPE [le|be] [SKIP]") < 0)
            return -1;
        v.raw = 1;
        for (i = 0; i < 3; i++) {
            static const char *nm[3] = {"NX", "NY", "NZ"};
            if (integer(c, 3 + i, 1, VP_MAX_DIM, nm[i], &d) < 0)
                return -1;
            v.dim[i] = (size_t)d;
        }
        t = c->tok[6];
        v.type = vp_ftype_parse(t);
        if (v.type == VP_FTYPE_NONE)
            return fail(c, "unknown TYPE '%s' (expected int8, uint8, int16, "
                           "uint16, int32, uint32, float32 or float64, or a "
                           "NRRD name such as short, ushort, double)", t);
        if (c->ntok > 7) {
            if (is(c->tok[7], "le"))
                v.big_endian = 0;
            else if (is(c->tok[7], "be"))
                v.big_endian = 1;
            else
                return fail(c, "unknown ENDIAN '%s' (expected le or be)",
                            c->tok[7]);
        }
        if (c->ntok > 8) {
            char *end;
            unsigned long long k;
            errno = 0;
            k = strtoull(c->tok[8], &end, 10);
            if (c->tok[8][0] == '-' || *end || errno)
                return fail(c, "bad SKIP '%s' (expected a byte count >= 0)",
                            c->tok[8]);
            v.skip = k;
        }
    }
    s->vol = v;
    s->have_volume = 1;
    s->changed |= SCENE_CH_VOLUME;
    return 0;
}

static int cmd_spacing(struct line_ctx *c)
{
    scene *s = c->s;
    double v[3];
    int i;

    if (!s->have_volume)
        return fail(c, "no volume set (expected a 'volume' line before "
                       "'spacing')");
    if (c->ntok == 2 && is(c->tok[1], "file")) {
        s->vol.have_spacing = 0;
        s->changed |= SCENE_CH_VOLUME;
        return 0;
    }
    if (nargs(c, 3, 3, "SX SY SZ, each > 0, or 'file'") < 0)
        return -1;
    for (i = 0; i < 3; i++) {
        static const char *nm[3] = {"SX", "SY", "SZ"};
        if (num(c, 1 + i, 0, 1e6, nm[i], &v[i]) < 0)
            return -1;
        if (!(v[i] > 0))
            return fail(c, "%s %s out of range (expected a spacing > 0)",
                        nm[i], c->tok[1 + i]);
    }
    s->vol.have_spacing = 1;
    for (i = 0; i < 3; i++)
        s->vol.spacing[i] = v[i];
    s->changed |= SCENE_CH_VOLUME;
    return 0;
}

int scene_volume_open(const scene_volume *v, vp_volfile *vf, char *err,
                      size_t errlen)
{
    int rc, i;

    if (v->raw)
        rc = vp_volfile_raw(vf, v->path, v->dim, v->type, v->big_endian,
                            v->skip, err, errlen);
    else
        rc = vp_volfile_open(vf, v->path, err, errlen);
    if (rc < 0 || !v->have_spacing)
        return rc;
    for (i = 0; i < 3; i++)
        vf->spacing[i] = v->spacing[i];
    return 0;
}

void scene_volume_key(const scene_volume *v, char *key, size_t len)
{
    snprintf(key, len, "%d %s %zu %zu %zu %d %d %llu %d %.17g %.17g %.17g",
             v->raw, v->path, v->dim[0], v->dim[1], v->dim[2], v->type,
             v->big_endian, (unsigned long long)v->skip, v->have_spacing,
             v->spacing[0], v->spacing[1], v->spacing[2]);
}

static int cmd_image(struct line_ctx *c)
{
    if (nargs(c, 2, 2, "W H") < 0 || set_word(c, 1, "W", "width", 0) < 0 ||
        set_word(c, 2, "H", "height", 0) < 0)
        return -1;
    c->s->changed |= SCENE_CH_IMAGE;
    return 0;
}

static int cmd_background(struct line_ctx *c)
{
    int i;
    if (nargs(c, 3, 3, "R G B, each 0..1") < 0)
        return -1;
    for (i = 0; i < 3; i++)
        if (set_word(c, 1 + i, i == 0 ? "R" : i == 1 ? "G" : "B",
                     "background", i) < 0)
            return -1;
    c->s->changed |= SCENE_CH_IMAGE;
    return 0;
}

static int cmd_opacity(struct line_ctx *c)
{
    scene *s = c->s;
    if (c->ntok < 2)
        return fail(c, "missing kind (expected 'scalar' or 'gradient')");
    if (is(c->tok[1], "scalar")) {
        if (parse_ramp(c, 2, "opacity_scalar", "V", 1e30) < 0)
            return -1;
    } else if (is(c->tok[1], "gradient")) {
        if (c->ntok == 3 && is(c->tok[2], "off"))
            s->p.opacity_gradient.n = 0;
        else if (parse_ramp(c, 2, "opacity_gradient", "G", 1e30) < 0)
            return -1;
    } else {
        return fail(c, "unknown kind '%s' (expected 'scalar' or "
                       "'gradient')", c->tok[1]);
    }
    s->changed |= SCENE_CH_TF;
    return 0;
}

static int cmd_color(struct line_ctx *c)
{
    const vp_setting *set = vp_setting_find("color");
    vp_color_ramp *r = &c->s->p.color;
    int n = c->ntok - 1, i, k;
    if (n == 1 && is(c->tok[1], "off")) {
        r->n = 0;
        c->s->changed |= SCENE_CH_TF;
        return 0;
    }
    if (n < 8 || n % 4 != 0)
        return fail(c, "%d values (expected groups V R G B, at least 2)", n);
    if (n / 4 > set->max)
        return fail(c, "%d points (expected at most %g)", n / 4, set->max);
    r->n = n / 4;
    for (i = 0; i < r->n; i++) {
        double x, v;
        char name[32];
        snprintf(name, sizeof name, "V%d", i);
        if (num(c, 1 + 4 * i, -1e30, 1e30, name, &x) < 0)
            return -1;
        if (i > 0 && !(x > r->x[i - 1]))
            return fail(c, "ramp out of order: V%d = %s after %g (expected "
                           "increasing values)", i, c->tok[1 + 4 * i],
                        (double)r->x[i - 1]);
        r->x[i] = (float)x;
        for (k = 0; k < 3; k++) {
            snprintf(name, sizeof name, "%c%d", "RGB"[k], i);
            if (point_num(c, 2 + 4 * i + k, set, name, &v) < 0)
                return -1;
            r->rgb[i][k] = (float)v;
        }
    }
    c->s->changed |= SCENE_CH_TF;
    return 0;
}

static int cmd_min_opacity(struct line_ctx *c)
{
    if (nargs(c, 1, 1, "A in [0, 1)") < 0 ||
        set_word(c, 1, "A", "min_opacity", 0) < 0)
        return -1;
    c->s->changed |= SCENE_CH_TF;
    return 0;
}

static int cmd_max_ray(struct line_ctx *c)
{
    if (nargs(c, 1, 1, "A in (0, 1]") < 0 ||
        set_word(c, 1, "A", "max_ray_opacity", 0) < 0)
        return -1;
    c->s->changed |= SCENE_CH_TF;
    return 0;
}

static int cmd_shading(struct line_ctx *c)
{
    vp_params *p = &c->s->p;
    if (c->ntok == 2 && is(c->tok[1], "off")) {
        p->shading = 0;
        c->s->changed |= SCENE_CH_SHADE;
        return 0;
    }
    if (c->ntok < 2 || !is(c->tok[1], "phong"))
        return fail(c, "expected 'off' or 'phong AMBIENT DIFFUSE SPECULAR "
                       "SHININESS [two-sided]'");
    if (nargs(c, 5, 6, "phong AMBIENT DIFFUSE SPECULAR SHININESS "
                       "[two-sided]") < 0 ||
        set_word(c, 2, "AMBIENT", "ambient", 0) < 0 ||
        set_word(c, 3, "DIFFUSE", "diffuse", 0) < 0 ||
        set_word(c, 4, "SPECULAR", "specular", 0) < 0 ||
        set_word(c, 5, "SHININESS", "shininess", 0) < 0)
        return -1;
    if (c->ntok == 7 && !is(c->tok[6], "two-sided"))
        return fail(c, "unknown flag '%s' (expected 'two-sided')", c->tok[6]);
    p->shading = 1;
    p->two_sided = c->ntok == 7;
    c->s->changed |= SCENE_CH_SHADE;
    return 0;
}

static int cmd_light(struct line_ctx *c, int *user_lights)
{
    vp_params *p = &c->s->p;
    const vp_setting *set = vp_setting_find("lights");
    double v[6] = {0, 0, 0, 1, 1, 1};
    int i;
    if (c->ntok == 2 && is(c->tok[1], "clear")) {
        p->nlights = 0;
        *user_lights = 1;
        c->s->changed |= SCENE_CH_SHADE;
        return 0;
    }
    if (c->ntok != 4 && c->ntok != 7)
        return fail(c, "%d arguments (expected DX DY DZ [R G B] or 'clear')",
                    c->ntok - 1);
    for (i = 0; i + 1 < c->ntok; i++) {
        static const char *nm[6] = {"DX", "DY", "DZ", "R", "G", "B"};
        if (i < 3 ? num(c, 1 + i, -1e6, 1e6, nm[i], &v[i]) < 0
                  : point_num(c, 1 + i, set, nm[i], &v[i]) < 0)
            return -1;
    }
    if (v[0] == 0 && v[1] == 0 && v[2] == 0)
        return fail(c, "zero direction (expected a non-zero vector)");
    if (!*user_lights) {        /* the first light replaces the default */
        p->nlights = 0;
        *user_lights = 1;
    }
    if (p->nlights >= set->max)
        return fail(c, "too many lights (expected at most %g; use 'light "
                       "clear')", set->max);
    for (i = 0; i < 3; i++) {
        p->lights[p->nlights].dir[i] = (float)v[i];
        p->lights[p->nlights].rgb[i] = (float)v[3 + i];
    }
    p->nlights++;
    c->s->changed |= SCENE_CH_SHADE;
    return 0;
}

static int cmd_depthcue(struct line_ctx *c)
{
    vp_params *p = &c->s->p;
    if (c->ntok == 2 && is(c->tok[1], "off")) {
        p->depthcue = 0;
        c->s->changed |= SCENE_CH_SHADE;
        return 0;
    }
    if (nargs(c, 2, 2, "'off' or FRONT DENSITY") < 0 ||
        set_word(c, 1, "FRONT", "dc_front", 0) < 0 ||
        set_word(c, 2, "DENSITY", "dc_density", 0) < 0)
        return -1;
    p->depthcue = 1;
    c->s->changed |= SCENE_CH_SHADE;
    return 0;
}

static int cmd_quality(struct line_ctx *c)
{
    if (nargs(c, 2, 2, "SLICES_PER_VOXEL IMAGE_SCALE") < 0 ||
        set_word(c, 1, "SLICES_PER_VOXEL", "slices_per_voxel", 0) < 0 ||
        set_word(c, 2, "IMAGE_SCALE", "image_scale", 0) < 0)
        return -1;
    c->s->changed |= SCENE_CH_QUALITY;
    return 0;
}

static int cmd_max_anisotropy(struct line_ctx *c)
{
    if (nargs(c, 1, 1, "R (0 = off)") < 0 ||
        set_word(c, 1, "R", "max_anisotropy", 0) < 0)
        return -1;
    c->s->changed |= SCENE_CH_QUALITY;
    return 0;
}

static int cmd_mode(struct line_ctx *c)
{
    const vp_setting *set = vp_setting_find("mode");
    char expect[128];
    int i;

    vp_setting_expect(set, expect, sizeof expect);
    if (nargs(c, 1, 1, expect) < 0)
        return -1;
    for (i = 0; set->words[i] && !is(c->tok[1], set->words[i]); i++)
        ;
    if (!set->words[i])
        return fail(c, "unknown mode '%s' for 'mode' (expected %s)",
                    c->tok[1], expect);
    vp_setting_put(set, &c->s->p, 0, i);
    c->s->changed |= SCENE_CH_QUALITY;
    return 0;
}

static int cmd_view(struct line_ctx *c)
{
    vp_params *p = &c->s->p;
    if (nargs(c, 1, 1, "'reset'") < 0)
        return -1;
    if (!is(c->tok[1], "reset"))
        return fail(c, "unknown argument '%s' (expected 'reset')", c->tok[1]);
    vp_view_identity(p->view);
    p->zoom = 1;
    p->tx = p->ty = 0;
    c->s->changed |= SCENE_CH_VIEW;
    return 0;
}

static int cmd_rotate(struct line_ctx *c)
{
    double deg;
    int axis;
    if (nargs(c, 2, 2, "x|y|z DEGREES") < 0)
        return -1;
    if (is(c->tok[1], "x"))
        axis = 0;
    else if (is(c->tok[1], "y"))
        axis = 1;
    else if (is(c->tok[1], "z"))
        axis = 2;
    else
        return fail(c, "bad axis '%s' (expected x, y or z)", c->tok[1]);
    if (num(c, 2, -1e6, 1e6, "DEGREES", &deg) < 0)
        return -1;
    /* rotations compose in the order given: the first applies first */
    vp_view_rotate(c->s->p.view, axis, deg);
    c->s->changed |= SCENE_CH_VIEW;
    return 0;
}

static int cmd_scale(struct line_ctx *c)
{
    double s;
    if (nargs(c, 1, 1, "S > 0") < 0 || word_num(c, 1, "S", "zoom", &s) < 0 ||
        set_value(c, "S", c->tok[1], "zoom", 0, c->s->p.zoom * s) < 0)
        return -1;
    c->s->changed |= SCENE_CH_VIEW;
    return 0;
}

static int cmd_translate(struct line_ctx *c)
{
    double x, y;
    if (nargs(c, 2, 2, "TX TY") < 0 || word_num(c, 1, "TX", "tx", &x) < 0 ||
        word_num(c, 2, "TY", "ty", &y) < 0 ||
        set_value(c, "TX", c->tok[1], "tx", 0, c->s->p.tx + x) < 0 ||
        set_value(c, "TY", c->tok[2], "ty", 0, c->s->p.ty + y) < 0)
        return -1;
    c->s->changed |= SCENE_CH_VIEW;
    return 0;
}

static int cmd_render(struct line_ctx *c)
{
    if (nargs(c, 0, 1, "nothing or FILE.png") < 0)
        return -1;
    if (!c->s->have_volume)
        return fail(c, "no volume set (expected a 'volume' line before the "
                       "first render)");
    if (c->ntok == 2) {
        if (strlen(c->tok[1]) >= sizeof c->s->render_file)
            return fail(c, "file name too long");
        snprintf(c->s->render_file, sizeof c->s->render_file, "%s",
                 c->tok[1]);
    } else {
        c->s->render_file[0] = '\0';
    }
    c->s->frames++;
    return SCENE_RENDER;
}

/* ---- public ---- */

void scene_init(scene *s)
{
    memset(s, 0, sizeof *s);
    vp_params_default(&s->p);
    s->changed = ~0u;
}

void scene_set_dir(scene *s, const char *dir)
{
    snprintf(s->dir, sizeof s->dir, "%s", dir ? dir : "");
}

void scene_rendered(scene *s)
{
    s->changed = 0;
    s->render_file[0] = '\0';
}

int scene_feed(scene *s, const char *file, int line, const char *text)
{
    static const char *names[] = {
        "volume", "image", "background", "opacity", "color", "min-opacity",
        "max-ray-opacity", "shading", "light", "depthcue", "quality", "mode",
        "view", "rotate", "scale", "translate", "render", "quit",
        "spacing", "max-anisotropy"};
    struct line_ctx c;
    char buf[8192];
    char *p;
    scene *tmp;
    int rc = SCENE_NONE, user_lights;
    size_t i;

    if (strlen(text) >= sizeof buf) {
        snprintf(s->err, sizeof s->err, "%s:%d: line too long (expected at "
                 "most %zu characters)", file ? file : "-", line,
                 sizeof buf - 1);
        return -1;
    }
    snprintf(buf, sizeof buf, "%s", text);
    if ((p = strchr(buf, '#')) != NULL)
        *p = '\0';
    memset(&c, 0, sizeof c);
    c.file = file;
    c.line = line;
    for (p = buf; *p;) {
        while (*p && isspace((unsigned char)*p))
            *p++ = '\0';
        if (!*p)
            break;
        if (c.ntok == MAX_TOK) {
            snprintf(s->err, sizeof s->err, "%s:%d: too many words (expected "
                     "at most %d)", file ? file : "-", line, MAX_TOK);
            return -1;
        }
        c.tok[c.ntok++] = p;
        while (*p && !isspace((unsigned char)*p))
            p++;
    }
    if (c.ntok == 0)
        return SCENE_NONE;
    c.cmd = c.tok[0];

    tmp = malloc(sizeof *tmp);
    if (!tmp) {
        snprintf(s->err, sizeof s->err, "%s:%d: out of memory",
                 file ? file : "-", line);
        return -1;
    }
    *tmp = *s;
    c.s = tmp;
    /* the first 'light' line replaces the default light */
    user_lights = s->lights_user;

    for (i = 0; i < sizeof names / sizeof names[0]; i++)
        if (is(c.cmd, names[i]))
            break;
    switch (i) {
    case 0: rc = cmd_volume(&c); break;
    case 1: rc = cmd_image(&c); break;
    case 2: rc = cmd_background(&c); break;
    case 3: rc = cmd_opacity(&c); break;
    case 4: rc = cmd_color(&c); break;
    case 5: rc = cmd_min_opacity(&c); break;
    case 6: rc = cmd_max_ray(&c); break;
    case 7: rc = cmd_shading(&c); break;
    case 8: rc = cmd_light(&c, &user_lights); break;
    case 9: rc = cmd_depthcue(&c); break;
    case 10: rc = cmd_quality(&c); break;
    case 11: rc = cmd_mode(&c); break;
    case 12: rc = cmd_view(&c); break;
    case 13: rc = cmd_rotate(&c); break;
    case 14: rc = cmd_scale(&c); break;
    case 15: rc = cmd_translate(&c); break;
    case 16: rc = cmd_render(&c); break;
    case 17:
        rc = nargs(&c, 0, 0, "no arguments") < 0 ? -1 : SCENE_QUIT;
        break;
    case 18: rc = cmd_spacing(&c); break;
    case 19: rc = cmd_max_anisotropy(&c); break;
    default:
        rc = fail(&c, "unknown command (expected one of volume, image, "
                      "background, opacity, color, min-opacity, "
                      "max-ray-opacity, shading, light, depthcue, quality, "
                      "mode, view, rotate, scale, translate, render, quit, "
                      "spacing, max-anisotropy)");
        break;
    }
    if (rc >= 0) {          /* the renderer's check, at this line */
        char why[512];
        if (vp_params_check(&tmp->p, why, sizeof why) != 0)
            rc = fail(&c, "%s", why);
    }
    if (rc < 0) {
        snprintf(s->err, sizeof s->err, "%s", tmp->err);
    } else {
        tmp->lights_user = user_lights;
        *s = *tmp;
    }
    free(tmp);
    return rc;
}

int scene_read_line(scene *s, FILE *f, const char *file, int lineno,
                    char *line, size_t len)
{
    size_t n = 0;
    int c, nul = 0, over = 0;

    while ((c = getc(f)) != EOF) {
        if (c == '\0')
            nul = 1;
        else if (n + 2 < len)
            line[n++] = (char)c;
        else if (c != '\n')
            over = 1;
        if (c == '\n')
            break;
    }
    line[n] = '\0';
    if (c == EOF && n == 0 && !nul && !over)
        return 0;
    if (over) {
        snprintf(s->err, sizeof s->err, "%s:%d: line too long (expected at "
                 "most %zu characters; the whole line is ignored)",
                 file ? file : "-", lineno, len - 2);
        return -1;
    }
    if (nul) {
        snprintf(s->err, sizeof s->err, "%s:%d: NUL byte in the line "
                 "(expected text; the whole line is ignored)",
                 file ? file : "-", lineno);
        return -1;
    }
    return 1;
}

/* The view as scene lines: R = Rz(c) Ry(b) Rx(a), the order in which
 * 'rotate x a', 'rotate y b', 'rotate z c' compose (vp_view_rotate). */
static int put_view(char *b, size_t len, const vp_params *p)
{
    const double *r = p->view;
    double a, bb, c, cb = hypot(r[0], r[4]);

    bb = atan2(-r[8], cb);
    if (cb > 1e-9) {
        a = atan2(r[9], r[10]);
        c = atan2(r[4], r[0]);
    } else {            /* b = +-90 degrees: only a - c or a + c counts */
        a = atan2(-r[6], r[5]);
        c = 0;
    }
    return snprintf(b, len, "view reset\nrotate x %.17g\nrotate y %.17g\n"
                    "rotate z %.17g\nscale %.17g\ntranslate %.17g %.17g\n",
                    a * 180 / M_PI, bb * 180 / M_PI, c * 180 / M_PI,
                    p->zoom, p->tx, p->ty);
}

static void put_ramp(char *b, size_t len, int *n, const char *name,
                     const vp_ramp *r)
{
    int i;

    *n += snprintf(b + *n, len - (size_t)*n, "%s", name);
    for (i = 0; i < r->n && (size_t)*n < len; i++)
        *n += snprintf(b + *n, len - (size_t)*n, " %.9g %.9g",
                       (double)r->x[i], (double)r->y[i]);
    if (r->n == 0 && (size_t)*n < len)
        *n += snprintf(b + *n, len - (size_t)*n, " off");
    if ((size_t)*n < len)
        *n += snprintf(b + *n, len - (size_t)*n, "\n");
}

int scene_write(const scene *s, const char *volpath, char *b, size_t len)
{
    const char *const *modes = vp_setting_find("mode")->words;
    const vp_params *p = &s->p;
    const char *abs = volpath ? volpath : s->vol.path;
    int n = 0, i;

    if (len == 0)
        return -1;
    b[0] = '\0';
#define PUT(...)                                                        \
    do {                                                                \
        if ((size_t)n < len)                                            \
            n += snprintf(b + n, len - (size_t)n, __VA_ARGS__);         \
    } while (0)
    if (s->have_volume && s->vol.raw)
        PUT("volume %s raw %zu %zu %zu %s %s %llu\n", abs, s->vol.dim[0],
            s->vol.dim[1], s->vol.dim[2], vp_ftype_name(s->vol.type),
            s->vol.big_endian ? "be" : "le",
            (unsigned long long)s->vol.skip);
    else if (s->have_volume)
        PUT("volume %s\n", abs);
    if (s->have_volume && s->vol.have_spacing)
        PUT("spacing %.17g %.17g %.17g\n", s->vol.spacing[0],
            s->vol.spacing[1], s->vol.spacing[2]);
    PUT("image %d %d\n", p->width, p->height);
    PUT("background %.9g %.9g %.9g\n", (double)p->background[0],
        (double)p->background[1], (double)p->background[2]);
    if ((size_t)n < len)
        put_ramp(b, len, &n, "opacity scalar", &p->opacity_scalar);
    if ((size_t)n < len)
        put_ramp(b, len, &n, "opacity gradient", &p->opacity_gradient);
    if (p->color.n == 0) {
        PUT("color off\n");
    } else {
        PUT("color");
        for (i = 0; i < p->color.n; i++)
            PUT(" %.9g %.9g %.9g %.9g", (double)p->color.x[i],
                (double)p->color.rgb[i][0], (double)p->color.rgb[i][1],
                (double)p->color.rgb[i][2]);
        PUT("\n");
    }
    PUT("min-opacity %.9g\nmax-ray-opacity %.9g\n", (double)p->min_opacity,
        (double)p->max_ray_opacity);
    if (p->shading)
        PUT("shading phong %.9g %.9g %.9g %.9g%s\n", (double)p->ambient,
            (double)p->diffuse, (double)p->specular, (double)p->shininess,
            p->two_sided ? " two-sided" : "");
    else
        PUT("shading off\n");
    PUT("light clear\n");
    for (i = 0; i < p->nlights; i++)
        PUT("light %.9g %.9g %.9g %.9g %.9g %.9g\n",
            (double)p->lights[i].dir[0], (double)p->lights[i].dir[1],
            (double)p->lights[i].dir[2], (double)p->lights[i].rgb[0],
            (double)p->lights[i].rgb[1], (double)p->lights[i].rgb[2]);
    if (p->depthcue)
        PUT("depthcue %.9g %.9g\n", (double)p->dc_front,
            (double)p->dc_density);
    else
        PUT("depthcue off\n");
    PUT("quality %d %.9g\n", p->slices_per_voxel, (double)p->image_scale);
    PUT("max-anisotropy %.9g\n", (double)p->max_anisotropy);
    PUT("mode %s\n", p->mode >= 0 && p->mode < VP_MODE_COUNT ? modes[p->mode]
        : "?");
    if ((size_t)n < len)
        n += put_view(b + n, len - (size_t)n, p);
#undef PUT
    return (size_t)n < len ? 0 : -1;
}

