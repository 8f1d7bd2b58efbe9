/*
 * test_scene.c: the scene language parser (common/scene.c): every
 * command's meaning, what changed between frames, and bad lines rejected
 * with a message naming file, line, command and the expected form, while
 * leaving the state untouched.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "scene.h"
#include "tap.h"

static scene S;

static int feed(const char *line)
{
    return scene_feed(&S, "t.scene", 7, line);
}

/* The line must fail, the message must contain want, state unchanged. */
static void bad(const char *line, const char *want)
{
    scene before = S;
    int rc = feed(line);
    tap_ok(rc == -1 && strstr(S.err, want) && strstr(S.err, "t.scene:7:") &&
               memcmp(&before.p, &S.p, sizeof S.p) == 0,
           "rejects '%s' -> \"%s\"", line, S.err);
}

int main(void)
{
    double m[16];
    int i;

    scene_init(&S);
    tap_ok(feed("  # just a comment") == SCENE_NONE, "comment line");
    tap_ok(feed("") == SCENE_NONE, "blank line");
    bad("render", "no volume set");
    tap_ok(feed("volume head.den") == SCENE_NONE && S.have_volume &&
               !strcmp(S.vol.path, "head.den") && !S.vol.raw,
           "volume PATH");
    scene_set_dir(&S, "/data/scenes");
    tap_ok(feed("volume v.raw raw 10 20 30 uint16 be 62") == SCENE_NONE &&
               !strcmp(S.vol.path, "/data/scenes/v.raw") && S.vol.raw &&
               S.vol.dim[0] == 10 && S.vol.dim[2] == 30 &&
               S.vol.type == VP_TYPE_UINT16 && S.vol.big_endian &&
               S.vol.skip == 62,
           "volume raw with endian and skip, relative to the scene dir");
    {
        /* every stored type, in our names and NRRD's */
        static const struct { const char *name; int t; } ty[] = {
            {"int8", VP_FTYPE_INT8}, {"signed char", VP_FTYPE_INT8},
            {"uchar", VP_FTYPE_UINT8}, {"short", VP_FTYPE_INT16},
            {"int16_t", VP_FTYPE_INT16}, {"ushort", VP_FTYPE_UINT16},
            {"int", VP_FTYPE_INT32}, {"uint", VP_FTYPE_UINT32},
            {"float", VP_FTYPE_FLOAT32}, {"double", VP_FTYPE_FLOAT64},
            {"float64", VP_FTYPE_FLOAT64}, {"uint32", VP_FTYPE_UINT32},
        };
        size_t k;
        int ok = 1;
        char line[128];
        for (k = 0; k < sizeof ty / sizeof ty[0]; k++) {
            /* NRRD's two-word names are one word in the scene syntax */
            if (strchr(ty[k].name, ' '))
                continue;
            snprintf(line, sizeof line, "volume v.raw raw 2 2 2 %s be",
                     ty[k].name);
            ok = ok && feed(line) == SCENE_NONE && S.vol.type == ty[k].t;
        }
        tap_ok(ok, "volume raw takes every stored type name");
        for (k = 0, ok = 1; k < sizeof ty / sizeof ty[0]; k++)
            ok = ok && vp_ftype_parse(ty[k].name) == ty[k].t;
        tap_ok(ok && vp_ftype_parse("signed short int") == VP_FTYPE_INT16 &&
                   vp_ftype_parse("unsigned long") == VP_FTYPE_NONE,
               "vp_ftype_parse: NRRD names, 64-bit integers refused");
    }
    tap_ok(feed("spacing 0.5 0.5 2") == SCENE_NONE && S.vol.have_spacing &&
               S.vol.spacing[2] == 2 && (S.changed & SCENE_CH_VOLUME),
           "spacing SX SY SZ overrides the volume's spacing");
    bad("spacing 1 0 1", "'spacing': SY 0 out of range (expected a spacing "
        "> 0)");
    bad("spacing 1 -1 1", "'spacing': SY -1 out of range");
    bad("spacing 1 nan 1", "'spacing': bad SY 'nan'");
    bad("spacing 1 1", "expected SX SY SZ");
    tap_ok(feed("spacing file") == SCENE_NONE && !S.vol.have_spacing,
           "spacing file: back to the file's spacing");
    tap_ok(feed("volume /abs/v.nrrd") == SCENE_NONE &&
               !strcmp(S.vol.path, "/abs/v.nrrd"),
           "absolute path kept");
    tap_ok(feed("image 300 200") == SCENE_NONE && S.p.width == 300 &&
               S.p.height == 200, "image W H");
    tap_ok(feed("opacity scalar 0 0 24 1 255 1") == SCENE_NONE &&
               S.p.opacity_scalar.n == 3 && S.p.opacity_scalar.x[1] == 24 &&
               S.p.opacity_scalar.y[1] == 1, "opacity scalar ramp");
    tap_ok(feed("opacity gradient 0 0 5 0 20 1 221 1") == SCENE_NONE &&
               S.p.opacity_gradient.n == 4, "opacity gradient ramp");
    tap_ok(feed("color 0 1 0 0 255 0 0 1") == SCENE_NONE && S.p.color.n == 2 &&
               S.p.color.rgb[1][2] == 1, "color ramp");
    tap_ok(feed("shading phong 0.18 0.35 0.39 10") == SCENE_NONE &&
               S.p.shading == 1 && fabsf(S.p.specular - 0.39f) < 1e-6f &&
               !S.p.two_sided, "shading phong");
    tap_ok(feed("light 0.3 0.3 1") == SCENE_NONE && S.p.nlights == 1 &&
               S.p.lights[0].rgb[0] == 1, "first light replaces the default");
    tap_ok(feed("light 0 1 0 0.5 0.5 0.5") == SCENE_NONE && S.p.nlights == 2,
           "second light adds");
    tap_ok(feed("light clear") == SCENE_NONE && S.p.nlights == 0,
           "light clear");
    tap_ok(feed("depthcue 1.4 1.5") == SCENE_NONE && S.p.depthcue &&
               fabsf(S.p.dc_density - 1.5f) < 1e-6f, "depthcue");
    tap_ok(feed("quality 2 1.5") == SCENE_NONE && S.p.slices_per_voxel == 2 &&
               S.p.image_scale == 1.5f, "quality");
    tap_ok(feed("mode octree") == SCENE_NONE && S.p.mode == VP_MODE_OCTREE,
           "mode");

    /* rotations compose in the order given: y 90 then x 90 maps the
     * object's +x axis (-> -z after y 90) to +y after x 90 */
    scene_rendered(&S);
    tap_ok(feed("view reset") == SCENE_NONE && S.changed == SCENE_CH_VIEW,
           "view reset marks only the view changed");
    feed("rotate y 90");
    feed("rotate x 90");
    memcpy(m, S.p.view, sizeof m);
    /* image of (1,0,0) = first column of m */
    tap_ok(fabs(m[0]) < 1e-12 && fabs(m[4] - 1) < 1e-12 && fabs(m[8]) < 1e-12,
           "rotate y 90 then x 90 sends +x to +y (got %g %g %g)", m[0], m[4],
           m[8]);
    feed("rotate z 45");
    {
        double det = m[0] * (m[5] * m[10] - m[6] * m[9]) -
                     m[1] * (m[4] * m[10] - m[6] * m[8]) +
                     m[2] * (m[4] * m[9] - m[5] * m[8]);
        tap_ok(fabs(det - 1) < 1e-12, "rotation stays orthonormal");
    }
    feed("scale 2");
    feed("scale 1.5");
    feed("translate 0.1 -0.2");
    tap_ok(fabs(S.p.zoom - 3) < 1e-12 && fabs(S.p.ty + 0.2) < 1e-12,
           "scale multiplies, translate adds");
    tap_ok(feed("render out.png") == SCENE_RENDER &&
               !strcmp(S.render_file, "out.png") && S.frames == 1,
           "render FILE");
    scene_rendered(&S);
    tap_ok(feed("opacity scalar 0 0 100 1") == SCENE_NONE &&
               S.changed == SCENE_CH_TF, "TF change marks only TF");
    tap_ok(feed("render") == SCENE_RENDER && S.render_file[0] == 0,
           "render without file");
    tap_ok(feed("quit") == SCENE_QUIT, "quit");

    /* bad input: message names file, line, command, expected form */
    bad("frobnicate 1", "'frobnicate': unknown command");
    bad("image 0 10", "'image': W 0 out of range for 'width' (expected "
        "1..8192)");
    bad("image 10.5 10", "W 10.5 out of range for 'width' (expected an "
        "integer in 1..8192)");
    bad("image 10", "expected W H");
    bad("image ten 10", "bad W 'ten'");
    bad("opacity scalar 0 0 50 1 40 1", "ramp out of order");
    bad("opacity scalar 0 0 50", "expected pairs");
    bad("opacity scalar 0 0 50 1.5", "A1 1.5 out of range");
    bad("opacity scalar 0 nan 50 1", "bad A0 'nan'");
    bad("opacity scalar 0 0 inf 1", "bad V1 'inf'");
    bad("opacity density 0 0 1 1", "unknown kind 'density'");
    bad("color 0 1 0 0 10 1 1", "expected groups V R G B");
    bad("rotate w 10", "bad axis 'w'");
    bad("rotate x", "expected x|y|z DEGREES");
    bad("scale 0", "'scale': S 0 out of range");
    bad("shading phong 1 2", "'shading'");
    bad("light 0 0 0", "zero direction");
    bad("quality 0 1", "SLICES_PER_VOXEL 0 out of range");
    bad("mode fast", "unknown mode 'fast'");
    bad("volume x.raw raw 0 1 1 uint8", "NX 0 out of range (expected 1..4096)");
    bad("volume x.raw raw 1 1 1 int64", "unknown TYPE 'int64'");
    bad("volume x.raw raw 1 1 1 uint8 middle", "unknown ENDIAN 'middle'");
    bad("min-opacity 2", "A 2 out of range");
    bad("max-ray-opacity 0", "A 0 out of range");
    bad("depthcue 1", "'depthcue'");
    bad("background 1 1", "'background'");
    bad("quit now", "'quit'");

    /* a light added after many lights overflows cleanly */
    feed("light clear");
    for (i = 0; i < VP_MAX_LIGHTS; i++)
        feed("light 0 0 1");
    bad("light 0 0 1", "too many lights");
    /* the renderer's own ranges (the settings table), at the line */
    bad("quality 3 1", "'quality': SLICES_PER_VOXEL 3 out of range for "
        "'slices_per_voxel' (expected 1, 2 or 4)");
    bad("quality 8 1", "expected 1, 2 or 4");
    {
        /* scene_write: the text parses back to the same state (floats
         * exactly, the view matrix through its three rotations within
         * 1e-12), also at b = 90 degrees where only a - c counts */
        static const char *views[] = {"rotate y 130\nrotate x -15",
                                      "rotate y 90\nrotate x 20",
                                      "rotate z 33\nrotate y -90"};
        for (int v = 0; v < 3; v++) {
            static char text[16384], line[512];
            scene A, B;
            double worst = 0;
            const char *t;
            int ok = 1;
            scene_init(&A);
            scene_feed(&A, "w", 1, "volume /data/head.den");
            scene_feed(&A, "w", 2, "opacity scalar 0 0 24.125 1 255 1");
            scene_feed(&A, "w", 3, "color 0 1 0.5 0.25 255 0.1 0.2 0.3");
            scene_feed(&A, "w", 4, "shading phong 0.18 0.35 0.39 10");
            scene_feed(&A, "w", 5, "depthcue 1.4 1.5");
            scene_feed(&A, "w", 6, "scale 1.7");
            scene_feed(&A, "w", 7, "translate 0.1 -0.2");
            for (t = views[v]; *t;) {
                size_t k = strcspn(t, "\n");
                snprintf(line, sizeof line, "%.*s", (int)k, t);
                ok = ok && scene_feed(&A, "w", 8, line) == SCENE_NONE;
                t += k + (t[k] == '\n');
            }
            ok = ok && scene_write(&A, NULL, text, sizeof text) == 0;
            scene_init(&B);
            for (t = text; ok && *t;) {
                size_t k = strcspn(t, "\n");
                snprintf(line, sizeof line, "%.*s", (int)k, t);
                ok = scene_feed(&B, "w", 1, line) >= 0;
                t += k + (t[k] == '\n');
            }
            for (i = 0; i < 16; i++)
                worst = fmax(worst, fabs(A.p.view[i] - B.p.view[i]));
            memcpy(B.p.view, A.p.view, sizeof A.p.view);
            tap_ok(ok && worst < 1e-12 && B.p.zoom == A.p.zoom &&
                       B.p.tx == A.p.tx &&
                       memcmp(&A.p, &B.p, sizeof A.p) == 0 &&
                       !strcmp(A.vol.path, B.vol.path),
                   "scene_write round trip, view %d (view error %.1e)", v,
                   worst);
        }
        tap_ok(scene_write(&S, NULL, (char[8]){0}, 8) == -1,
               "scene_write refuses a buffer too small");
    }
    return tap_done();
}
