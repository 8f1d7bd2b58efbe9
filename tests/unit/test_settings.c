/*
 * test_settings.c: walks the renderer's settings table (vp.h,
 * volpack/vp_settings.c) and checks that the three readers of a setting
 * agree with it: for every entry, a scene line just outside its range is
 * refused at its line (the message names file:line and the setting, the
 * state is kept) and values inside are accepted and stored; the renderer
 * (vp_params_check, vp_params_set) refuses the same outside values; and
 * the frame message carries the entry in its part and only there; the
 * effects (vp_params_effects, read from the table's effect column) follow
 * each setting on and off as the walk's own column says; and the manual
 * page common/pvr-scene.5 gives each setting's range and default exactly
 * as the table does (read from the top of the tree).  A new setting
 * without a scene line and an effect here fails the walk.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "msg.h"
#include "scene.h"
#include "tap.h"
#include "vp.h"

/* The scene line of each numeric setting: "%s" is the value under test,
 * {NAME} the table's default of another setting on the same line.  A
 * NULL line: the scene sets it by words only (a flag), or not at all.
 * The columns must all be given (-Wmissing-field-initializers), so a new
 * setting cannot come without its effect. */
static const struct {
    const char *name;
    const char *line;
    unsigned fx, needs;         /* the effect it turns on, and what that
                                   effect needs besides (VP_FX_*) */
} lines[] = {
    {"zoom", "scale %s", 0, 0},
    {"tx", "translate %s {ty}", 0, 0},
    {"ty", "translate {tx} %s", 0, 0},
    {"width", "image %s {height}", 0, 0},
    {"height", "image {width} %s", 0, 0},
    {"background", "background %s {background} {background}", 0, 0},
    {"min_opacity", "min-opacity %s", 0, 0},
    {"max_ray_opacity", "max-ray-opacity %s", 0, 0},
    {"shading", NULL, VP_FX_SHADING, 0},  /* 'shading off' / 'phong ...' */
    {"ambient", "shading phong %s {diffuse} {specular} {shininess}", 0, 0},
    {"diffuse", "shading phong {ambient} %s {specular} {shininess}", 0, 0},
    {"specular", "shading phong {ambient} {diffuse} %s {shininess}",
     VP_FX_SPECULAR, VP_FX_SHADING},
    {"shininess", "shading phong {ambient} {diffuse} {specular} %s", 0, 0},
    {"two_sided", NULL, 0, 0},          /* the word 'two-sided' */
    {"depthcue", NULL, VP_FX_DEPTHCUE, 0},  /* 'depthcue off' / 'F D' */
    {"dc_front", "depthcue %s {dc_density}", 0, 0},
    {"dc_density", "depthcue {dc_front} %s", 0, 0},
    {"slices_per_voxel", "quality %s {image_scale}", 0, 0},
    {"image_scale", "quality {slices_per_voxel} %s", 0, 0},
    {"mode", "mode %s", 0, 0},
    {"max_anisotropy", "max-anisotropy %s", 0, 0},
};

/* Compound settings: a scene line with a bad value and a good one, and
 * the effect each turns on. */
static const struct {
    const char *name;
    const char *bad, *good;
    unsigned fx, needs;
} compound[] = {
    {"opacity_scalar", "opacity scalar 0 0 255 1.5", "opacity scalar 0 0 "
     "100 0.5 255 1", 0, 0},
    {"opacity_gradient", "opacity gradient 0 0 100 2", "opacity gradient 0 "
     "0 100 1", VP_FX_GRADIENT_OPACITY, 0},
    {"color", "color 0 0 0 0 255 1 1 2", "color 0 0 0 0 255 1 0.5 1",
     VP_FX_COLOR, 0},
    {"lights", "light 0 0 1 1 2 1", "light 0 1 1 1 0.5 1", 0, 0},
    {"view", NULL, "rotate y 30", 0, 0},   /* rotations keep it orthonormal */
};

static scene S;

static const char *line_of(const char *name, int *found)
{
    size_t i;
    *found = 0;
    for (i = 0; i < sizeof lines / sizeof lines[0]; i++)
        if (!strcmp(lines[i].name, name)) {
            *found = 1;
            return lines[i].line;
        }
    for (i = 0; i < sizeof compound / sizeof compound[0]; i++)
        if (!strcmp(compound[i].name, name)) {
            *found = 2;
            return NULL;
        }
    return NULL;
}

/* Expand a line template with value in place of %s. */
static void expand(char *out, size_t len, const char *tmpl,
                   const char *value)
{
    vp_params d;
    size_t n = 0;
    const char *p = tmpl;

    vp_params_default(&d);
    out[0] = '\0';
    while (*p && n + 1 < len) {
        if (p[0] == '%' && p[1] == 's') {
            n += (size_t)snprintf(out + n, len - n, "%s", value);
            p += 2;
        } else if (*p == '{') {
            char name[64];
            const char *e = strchr(p, '}');
            size_t k = (size_t)(e - p - 1);
            memcpy(name, p + 1, k);
            name[k] = '\0';
            n += (size_t)snprintf(out + n, len - n, "%.9g",
                                  vp_setting_get(vp_setting_find(name), &d,
                                                 0));
            p = e + 1;
        } else {
            out[n++] = *p++;
            out[n] = '\0';
        }
    }
}

/* The line must be refused at t.scene:9 naming the setting, leaving the
 * state as it was. */
static void refused(const char *line, const char *name)
{
    scene before;
    char quoted[80];
    int rc;

    scene_init(&S);
    before = S;
    rc = scene_feed(&S, "t.scene", 9, line);
    snprintf(quoted, sizeof quoted, "'%s'", name);
    tap_ok(rc == -1 && strstr(S.err, "t.scene:9: ") == S.err
               && strstr(S.err, quoted)
               && memcmp(&before.p, &S.p, sizeof S.p) == 0,
           "%s: '%s' refused at its line: %s", name, line, S.err);
}

static void accepted(const vp_setting *s, const char *line, double v)
{
    int rc;
    double got;

    scene_init(&S);
    rc = scene_feed(&S, "t.scene", 9, line);
    got = vp_setting_get(s, &S.p, 0);
    tap_ok(rc == SCENE_NONE && fabs(got - v) <= 1e-6 * fmax(1, fabs(v)),
           "%s: '%s' accepted, stored %.9g%s%s", s->name, line, got,
           rc ? ": " : "", rc ? S.err : "");
}

/* The renderer refuses v as value 0 of s, naming the setting. */
static void renderer_refuses(const vp_setting *s, double v)
{
    vp_params p;
    vp_context *ctx = vp_context_new();
    char err[256], quoted[80];
    int rc1, rc2;

    vp_params_default(&p);
    vp_setting_put(s, &p, 0, v);
    rc1 = vp_params_check(&p, err, sizeof err);
    rc2 = vp_params_set(ctx, &p);
    snprintf(quoted, sizeof quoted, "'%s'", s->name);
    tap_ok(rc1 == VP_ERR_BAD_VALUE && rc2 == VP_ERR_BAD_VALUE
               && strstr(err, quoted) && strstr(vp_error(ctx), quoted),
           "%s: renderer refuses %.9g: %s", s->name, v, err);
    vp_context_free(ctx);
}

/* Values just outside and inside a numeric entry. */
static int outside(const vp_setting *s, double out[3])
{
    int n = 0;
    double step = s->type == VP_SET_INT ? 1 : 1e-3 * fmax(1, fabs(s->max));
    out[n++] = s->flags & VP_SET_MIN_OPEN ? s->min
        : s->min - (s->type == VP_SET_INT ? 1 : 1e-3 * fmax(1, fabs(s->min)));
    out[n++] = s->flags & VP_SET_MAX_OPEN ? s->max : s->max + step;
    if (s->flags & VP_SET_POW2)
        out[n++] = s->min * 2 + 1;      /* between two powers */
    else if (s->type == VP_SET_INT && s->max > s->min)
        out[n++] = s->min + 0.5;
    return n;
}

static int inside(const vp_setting *s, double in[3])
{
    int n = 0;
    if (!(s->flags & VP_SET_MIN_OPEN))
        in[n++] = s->min;
    if (!(s->flags & VP_SET_MAX_OPEN))
        in[n++] = s->max;
    in[n++] = s->flags & VP_SET_POW2 ? s->min * 2
        : s->type == VP_SET_INT ? floor((s->min + s->max) / 2)
        : (s->min + s->max) / 2;
    return n;
}

static void walk_scene(const vp_setting *s)
{
    char line[256], val[64];
    double v[3];
    int n, i, found;
    const char *tmpl = line_of(s->name, &found);

    if (!tap_ok(found, "%s: the walk knows its scene line", s->name))
        return;
    if (found == 2) {
        for (i = 0; i < (int)(sizeof compound / sizeof compound[0]); i++)
            if (!strcmp(compound[i].name, s->name)) {
                if (compound[i].bad)
                    refused(compound[i].bad, s->name);
                scene_init(&S);
                tap_ok(scene_feed(&S, "t.scene", 9, compound[i].good)
                           == SCENE_NONE, "%s: '%s' accepted", s->name,
                       compound[i].good);
            }
        return;
    }
    if (tmpl == NULL) {         /* a flag the scene sets by words */
        tap_ok(s->type == VP_SET_INT && s->min == 0 && s->max == 1,
               "%s: set by words only, a flag 0..1", s->name);
        return;
    }
    if (s->words) {             /* an enum: its words, and an unknown one */
        for (i = 0; s->words[i]; i++) {
            expand(line, sizeof line, tmpl, s->words[i]);
            accepted(s, line, i);
        }
        expand(line, sizeof line, tmpl, "nosuch");
        refused(line, s->name);
        return;
    }
    n = outside(s, v);
    for (i = 0; i < n; i++) {
        snprintf(val, sizeof val, "%.9g", v[i]);
        expand(line, sizeof line, tmpl, val);
        refused(line, s->name);
        if (s->type != VP_SET_INT || v[i] == floor(v[i]))
            renderer_refuses(s, v[i]);  /* an int field holds no 1.5 */
    }
    n = inside(s, v);
    for (i = 0; i < n; i++) {
        snprintf(val, sizeof val, "%.9g", v[i]);
        expand(line, sizeof line, tmpl, val);
        accepted(s, line, v[i]);
    }
}

/* A valid value of s in p unlike the default. */
static void change(const vp_setting *s, vp_params *p)
{
    double in[3];
    int k;
    switch (s->type) {
    case VP_SET_RAMP: {
        vp_ramp *r = (vp_ramp *)((char *)p + s->offset);
        r->n = 3;
        r->x[0] = 1, r->y[0] = 0.25f;
        r->x[1] = 7, r->y[1] = 0.5f;
        r->x[2] = 90, r->y[2] = 0.75f;
        break;
    }
    case VP_SET_COLOR_RAMP:
        p->color.n = 2;
        p->color.x[1] = 200;
        p->color.rgb[0][1] = 0.25f;
        p->color.rgb[1][0] = 1;
        break;
    case VP_SET_LIGHTS:
        p->nlights = 2;
        p->lights[1].dir[0] = -1;
        p->lights[1].rgb[2] = 0.5f;
        break;
    case VP_SET_VIEW:
        vp_view_rotate(p->view, 2, 40);
        break;
    default:
        inside(s, in);
        for (k = 0; k < s->count; k++) {
            double v = in[0] != vp_setting_get(s, p, k) ? in[0] : in[1];
            vp_setting_put(s, p, k, v);
        }
        break;
    }
}

static void walk_msg(const vp_setting *s)
{
    vp_params d, p, q;
    static msg_frame f, g;
    msg_buf b;
    char err[256];
    int rc;
    unsigned other;

    f.frame = 3;

    vp_params_default(&d);
    p = d;
    change(s, &p);
    msg_buf_init(&b);
    f.what = s->part == VP_PART_VIEW ? MSG_FR_VIEW : MSG_FR_TF;
    other = f.what ^ (MSG_FR_VIEW | MSG_FR_TF);
    msg_pack_frame(&b, &f, &p);
    q = d;
    rc = msg_unpack_frame(&g, &q, b.p, b.len, err, sizeof err);
    tap_ok(rc == 0
               && memcmp((char *)&p + s->offset, (char *)&d + s->offset,
                         s->size) != 0
               && memcmp((char *)&p + s->offset, (char *)&q + s->offset,
                         s->size) == 0,
           "%s: frame message round trip in its part%s%s", s->name,
           rc ? ": " : "", rc ? err : "");
    f.what = other;
    msg_pack_frame(&b, &f, &p);
    q = d;
    rc = msg_unpack_frame(&g, &q, b.p, b.len, err, sizeof err);
    tap_ok(rc == 0 && memcmp((char *)&d + s->offset,
                             (char *)&q + s->offset, s->size) == 0,
           "%s: not in the other part", s->name);
    msg_buf_free(&b);
}

/* The effect and needs the walk expects of a setting (its lines). */
static void expected_fx(const char *name, unsigned *fx, unsigned *needs)
{
    size_t i;
    *fx = *needs = 0;
    for (i = 0; i < sizeof lines / sizeof lines[0]; i++)
        if (!strcmp(lines[i].name, name))
            *fx = lines[i].fx, *needs = lines[i].needs;
    for (i = 0; i < sizeof compound / sizeof compound[0]; i++)
        if (!strcmp(compound[i].name, name))
            *fx = compound[i].fx, *needs = compound[i].needs;
}

/* A valid value of s that is on (a number not 0, a ramp with points, a
 * colour ramp not one grey), or off; 0 if s has no such value. */
static int put_state(const vp_setting *s, vp_params *p, int on)
{
    int k;
    switch (s->type) {
    case VP_SET_RAMP:
        if (!on) {
            if (s->min > 0)
                return 0;
            ((vp_ramp *)((char *)p + s->offset))->n = 0;
            return 1;
        }
        change(s, p);
        return 1;
    case VP_SET_COLOR_RAMP:
        if (!on) {                      /* two points of one grey */
            vp_color_ramp *r = (vp_color_ramp *)((char *)p + s->offset);
            r->n = 2;
            r->x[0] = 0, r->x[1] = 100;
            for (k = 0; k < 3; k++)
                r->rgb[0][k] = r->rgb[1][k] = 0.5f;
            return 1;
        }
        change(s, p);
        return 1;
    case VP_SET_INT:
    case VP_SET_FLOAT:
    case VP_SET_DOUBLE: {
        double v = on ? s->max : s->min;
        if (on ? v == 0 : v != 0 || (s->flags & VP_SET_MIN_OPEN))
            return 0;
        for (k = 0; k < s->count; k++)
            vp_setting_put(s, p, k, v);
        return 1;
    }
    default:
        return 0;
    }
}

/* The effects come from the table: each setting, on and off, changes
 * vp_params_effects by its own effect only, and an effect whose needs are
 * off stays off.  The walk's own column is the reference. */
static void walk_effects(const vp_setting *s, const vp_setting *set,
                         size_t n)
{
    vp_params d, p;
    unsigned fx, needs, base, got, mask;
    size_t i;
    int on;

    vp_params_default(&d);
    expected_fx(s->name, &fx, &needs);
    tap_ok(s->effect == fx && s->effect_needs == needs,
           "%s: the table's effect 0x%x (needs 0x%x) is the walk's 0x%x "
           "(0x%x)", s->name, s->effect, s->effect_needs, fx, needs);
    /* the base: defaults with the needs on */
    for (i = 0; i < n; i++) {
        unsigned f2, n2;
        expected_fx(set[i].name, &f2, &n2);
        if (f2 && (f2 & needs))
            put_state(&set[i], &d, 1);
    }
    base = vp_params_effects(&d);
    /* its effect and those that need it may change, nothing else */
    mask = fx;
    for (i = 0; fx && i < n; i++) {
        unsigned f2, n2;
        expected_fx(set[i].name, &f2, &n2);
        if (n2 & fx)
            mask |= f2;
    }
    for (on = 0; on <= 1; on++) {
        p = d;
        if (!put_state(s, &p, on))
            continue;
        got = vp_params_effects(&p);
        tap_ok((got & fx) == (on ? fx : 0) && (on || !(got & mask))
                   && (got & ~mask) == (base & ~mask),
               "%s %s: effects 0x%x (base 0x%x, its effect 0x%x, with "
               "those needing it 0x%x)", s->name, on ? "on" : "off", got,
               base, fx, mask);
    }
    if (needs) {                /* on, with its needs off */
        vp_params_default(&p);
        put_state(s, &p, 1);
        got = vp_params_effects(&p);
        tap_ok(!(got & fx), "%s on without 0x%x: effects 0x%x", s->name,
               needs, got);
    }
}

/* ---- the manual page's ranges and defaults ---- */

#define MAN_PAGE "common/pvr-scene.5"
#define MAN_MAX 65536

static char man[MAN_MAX];

/* The page as plain words: request names, quotes, font escapes and
 * "\&" dropped, "\-" as '-', and each entry (a .TP paragraph) starting
 * on a line of its own that begins with "@ " and its heading. */
static int man_load(void)
{
    FILE *f = fopen(MAN_PAGE, "r");
    char line[1024];
    size_t n = 0;

    if (!f)
        return 0;
    while (fgets(line, sizeof line, f) && n + sizeof line * 2 < MAN_MAX) {
        const char *p = line;
        if (!strncmp(line, ".TP", 3) || !strncmp(line, ".SH", 3)) {
            n += (size_t)snprintf(man + n, MAN_MAX - n, "\n@ ");
            continue;
        }
        if (line[0] == '.') {       /* ".B word", ".BI a b": the words */
            while (*p && *p != ' ' && *p != '\n')
                p++;
        }
        for (; *p && *p != '\n'; p++) {
            if (p[0] == '\\' && (p[1] == '-' || p[1] == '&')) {
                if (p[1] == '-')
                    man[n++] = '-';
                p++;
            } else if (p[0] == '\\' && p[1] == 'f' && p[2]) {
                p += 2;
            } else if (*p != '"') {
                man[n++] = *p;
            }
        }
        man[n++] = ' ';
    }
    man[n] = '\0';
    fclose(f);
    return 1;
}

/* The entry whose heading starts with command cmd: a copy in out. */
static int man_entry(const char *cmd, char *out, size_t len)
{
    const char *e = man;
    size_t k = strlen(cmd);
    while ((e = strstr(e, "\n@ ")) != NULL) {
        const char *h = e + 3, *end;
        while (*h == ' ')
            h++;
        e += 3;
        if (strncmp(h, cmd, k) || (h[k] != ' ' && h[k] != '\0'))
            continue;
        end = strstr(h, "\n@ ");
        k = end ? (size_t)(end - h) : strlen(h);
        if (k >= len)
            k = len - 1;
        memcpy(out, h, k);
        out[k] = '\0';
        return 1;
    }
    return 0;
}

/* text occurs in s as a whole word (not inside a longer number). */
static int has_word(const char *s, const char *text)
{
    size_t k = strlen(text);
    const char *p = s;
    while ((p = strstr(p, text)) != NULL) {
        char before = p == s ? ' ' : p[-1], after = p[k];
        if (after == '.' && !(p[k + 1] >= '0' && p[k + 1] <= '9'))
            after = ' ';            /* the end of a sentence */
        if (!strchr("0123456789.", before) && !strchr("0123456789.", after))
            return 1;
        p++;
    }
    return 0;
}

/* The numbers after the first "default" or "defaults" that is followed
 * by a number: up to max of them into v; their count. */
static int man_defaults(const char *entry, double *v, int max)
{
    const char *p = entry;
    while ((p = strstr(p, "default")) != NULL) {
        const char *q = p + 7;
        int n = 0;
        char *end;
        if (*q == 's')
            q++;
        while (n < max) {
            double x;
            while (*q == ' ')
                q++;
            x = strtod(q, &end);
            if (end == q || !strchr(" ,;:)", *end))
                break;
            v[n++] = x;
            q = end + (*end != ' ');
        }
        if (n > 0)
            return n;
        p++;
    }
    return 0;
}

/* The command of a scene line template, its words before the first
 * value ("shading phong"), and which of its values is "%s". */
static void template_cmd(const char *tmpl, char *cmd, size_t len, int *pos)
{
    const char *p = tmpl;
    size_t n = 0;
    *pos = -1;
    cmd[0] = '\0';
    while (*p) {
        const char *w = p;
        while (*p && *p != ' ')
            p++;
        if (*w == '%' || *w == '{' || ((*w >= '0' && *w <= '9')
                                       || *w == '-')) {
            int k = 0;
            for (w = tmpl + n; *w; w++)
                if (*w == '%' || *w == '{') {
                    if (*w == '%')
                        *pos = k;
                    k++;
                }
            return;
        }
        n = (size_t)(p - tmpl);
        if (n >= len)
            return;
        memcpy(cmd, tmpl, n);
        cmd[n] = '\0';
        while (*p == ' ')
            p++;
    }
}

/* The table's range text as the page writes numbers (1e6, not 1e+06). */
static void expect_text(const vp_setting *s, char *out, size_t len)
{
    char raw[128];
    size_t i, n = 0;
    vp_setting_expect(s, raw, sizeof raw);
    for (i = 0; raw[i] && n + 1 < len; i++) {
        if (raw[i] == 'e' && (raw[i + 1] == '+' || raw[i + 1] == '-')) {
            out[n++] = 'e';
            if (raw[i + 1] == '-')
                out[n++] = '-';
            i++;
            while (raw[i + 1] == '0')
                i++;
            continue;
        }
        out[n++] = raw[i];
    }
    out[n] = '\0';
}

/* Every numeric setting's range, as the table's check words it, and its
 * default are in the page's entry for its scene command; an enum's words
 * are in the heading and its default is "(the default)"; a ramp's or the
 * lights' count and value range too.  Flags set by words (shading,
 * two-sided, depthcue) have no range to show. */
static void walk_man(const vp_setting *s)
{
    char cmd[64], entry[4096], range[128], want[160];
    double v[8];
    int pos = -1, found, nd, i;
    const char *tmpl = line_of(s->name, &found);

    if (found == 2) {
        for (i = 0; i < (int)(sizeof compound / sizeof compound[0]); i++)
            if (!strcmp(compound[i].name, s->name))
                template_cmd(compound[i].good, cmd, sizeof cmd, &pos);
        if (s->type == VP_SET_VIEW)
            return;
        if (!tap_ok(man_entry(cmd, entry, sizeof entry), "%s: '%s' has an "
                    "entry in " MAN_PAGE, s->name, cmd))
            return;
        snprintf(want, sizeof want, "at most %g", s->max);
        snprintf(range, sizeof range, "%g..%g", s->vmin, s->vmax);
        tap_ok(strstr(entry, want) && has_word(entry, range),
               "%s: " MAN_PAGE " says '%s' and '%s' as the table does",
               s->name, want, range);
        return;
    }
    if (!tmpl)
        return;
    template_cmd(tmpl, cmd, sizeof cmd, &pos);
    if (!tap_ok(man_entry(cmd, entry, sizeof entry), "%s: '%s' has an "
                "entry in " MAN_PAGE, s->name, cmd))
        return;
    if (s->words) {
        int all = 1;
        for (i = 0; s->words[i]; i++)
            all &= has_word(entry, s->words[i]);
        snprintf(want, sizeof want, "%s (the default)",
                 s->words[(int)s->def]);
        tap_ok(all && strstr(entry, want), "%s: " MAN_PAGE " names every "
               "word and '%s'", s->name, want);
        return;
    }
    expect_text(s, range, sizeof range);
    tap_ok(has_word(entry, range), "%s: " MAN_PAGE " gives the table's "
           "range '%s' under '%s'", s->name, range, cmd);
    nd = man_defaults(entry, v, 8);
    tap_ok(pos >= 0 && pos < nd
               && fabs(v[pos] - s->def) <= 1e-6 * fmax(1, fabs(s->def)),
           "%s: " MAN_PAGE " gives default %g as value %d after 'default' "
           "under '%s' (the table: %g)", s->name,
           pos >= 0 && pos < nd ? v[pos] : NAN, pos + 1, cmd, s->def);
}

int main(void)
{
    size_t n, i, j;
    const vp_setting *set = vp_settings(&n);
    vp_params d;
    char err[256];

    vp_params_default(&d);
    tap_ok(vp_params_check(&d, err, sizeof err) == 0,
           "the defaults pass the check");
    /* the table covers vp_params: its fields' sizes add up to the
     * struct's (up to padding between fields) and do not overlap */
    {
        size_t sum = 0;
        int overlap = 0;
        for (i = 0; i < n; i++) {
            sum += set[i].size;
            for (j = 0; j < n; j++)
                if (i != j && set[j].offset > set[i].offset
                    && set[j].offset < set[i].offset + set[i].size)
                    overlap = 1;
        }
        tap_ok(!overlap && sum <= sizeof(vp_params)
                   && sum + 8 * n >= sizeof(vp_params),
               "the table covers vp_params (%zu of %zu bytes)", sum,
               sizeof(vp_params));
    }
    for (i = 0; i < n; i++) {
        walk_scene(&set[i]);
        walk_msg(&set[i]);
        walk_effects(&set[i], set, n);
        if (set[i].type <= VP_SET_DOUBLE) {
            int k, ok = 1;
            for (k = 0; k < set[i].count; k++)
                ok &= vp_setting_get(&set[i], &d, k)
                    == (set[i].type == VP_SET_FLOAT ? (double)(float)set[i].def
                        : set[i].def);
            tap_ok(ok && vp_setting_check(&set[i], set[i].def, err,
                                          sizeof err) == 0,
                   "%s: default %g is the table's and valid", set[i].name,
                   set[i].def);
        }
    }
    if (tap_ok(man_load(), "the manual page " MAN_PAGE " is readable "
               "(run from the top of the tree)"))
        for (i = 0; i < n; i++)
            walk_man(&set[i]);
    vp_params_default(&d);
    tap_ok(vp_params_effects(&d) == 0, "the defaults call for no effect "
           "(0x%x)", vp_params_effects(&d));
    /* the must-show case, as a user writes it */
    scene_init(&S);
    tap_ok(scene_feed(&S, "ch2.scene", 12, "quality 3 1") == -1
               && !strcmp(S.err, "ch2.scene:12: 'quality': SLICES_PER_VOXEL"
                          " 3 out of range for 'slices_per_voxel' "
                          "(expected 1, 2 or 4)"),
           "quality 3 1: %s", S.err);
    return tap_done();
}
