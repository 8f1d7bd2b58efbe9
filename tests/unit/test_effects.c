/*
 * test_effects.c: "simulate only the effects a scene calls for".
 *
 * For each effect (gradient opacity, shading, specular, colour, depth
 * cue) render a scene without it and assert, from the renderer's own
 * statistics (vp_stats.effects / .rebuilt), that the inactive effect
 * built nothing; that scenes differing only by a setting of an inactive
 * effect give bit-identical images; and that switching one effect on or
 * changing one input between frames rebuilds only what depends on it.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tap.h"
#include "vp.h"

#define N 40
#define W 96

static unsigned char vox[N * N * N];
static float img_a[W * W * 4], img_b[W * W * 4];

static vp_context *new_ctx(void)
{
    vp_context *c = vp_context_new();
    vp_brick b;
    int i;
    memset(&b, 0, sizeof b);
    for (i = 0; i < 3; i++)
        b.dim[i] = b.hi[i] = b.ghi[i] = N;
    if (!c || vp_volume_set(c, &b, VP_TYPE_UINT8, vox) < 0) {
        fprintf(stderr, "setup failed: %s\n", c ? vp_error(c) : "no memory");
        exit(1);
    }
    return c;
}

static void base_params(vp_params *p)
{
    vp_params_default(p);
    p->width = p->height = W;
    p->opacity_scalar.n = 3;
    p->opacity_scalar.x[0] = 0;   p->opacity_scalar.y[0] = 0;
    p->opacity_scalar.x[1] = 60;  p->opacity_scalar.y[1] = 0.3f;
    p->opacity_scalar.x[2] = 255; p->opacity_scalar.y[2] = 0.9f;
    p->opacity_gradient.n = 0;
    p->color.n = 0;
    p->shading = 0;
    p->depthcue = 0;
    p->min_opacity = 0.01f;
    p->max_ray_opacity = 1.0f;
    /* a view within one principal axis (z) */
    {
        double t = 20 * M_PI / 180, c = cos(t), s = sin(t);
        double m[16] = {c, 0, s, 0, 0, 1, 0, 0, -s, 0, c, 0, 0, 0, 0, 1};
        memcpy(p->view, m, sizeof m);
    }
}

/* Render p on ctx into img; return the stats. */
static vp_stats render(vp_context *c, const vp_params *p, float *img)
{
    vp_stats st;
    memset(&st, 0, sizeof st);
    if (vp_params_set(c, p) < 0 || vp_render(c, img) < 0) {
        fprintf(stderr, "render failed: %s\n", vp_error(c));
        exit(1);
    }
    vp_stats_get(c, &st);
    return st;
}

/* Render a and b on fresh contexts; return 1 if bit-identical. */
static int same_image(const vp_params *a, const vp_params *b)
{
    vp_context *c1 = new_ctx(), *c2 = new_ctx();
    render(c1, a, img_a);
    render(c2, b, img_b);
    vp_context_free(c1);
    vp_context_free(c2);
    return memcmp(img_a, img_b, sizeof img_a) == 0;
}

static int differ(const vp_params *a, const vp_params *b)
{
    return !same_image(a, b);
}

int main(void)
{
    char err[256];
    size_t dim[3] = {N, N, N};
    vp_params p, q;
    vp_stats st, st_grey, st_shade;
    vp_context *c;

    if (vp_gen_volume(vox, VP_TYPE_UINT8, dim, VP_GEN_MARSCHNER_LOBB, err,
                      sizeof err) < 0) {
        fprintf(stderr, "%s\n", err);
        return 1;
    }

    /* 1. the cheapest scene: unshaded, grey, no gradient, no depth cue */
    base_params(&p);
    c = new_ctx();
    st = render(c, &p, img_a);
    st_grey = st;
    tap_ok(st.effects == 0, "unshaded grey scene: no effect active (0x%x)",
           st.effects);
    tap_ok(!(st.rebuilt & (VP_BUILT_GRADIENT | VP_BUILT_NORMALS |
                           VP_BUILT_SHADE_TABLE)),
           "unshaded grey scene: no gradient, normals or shade table built "
           "(rebuilt 0x%x)", st.rebuilt);
    tap_diag("unshaded grey: %.2f bytes per classified voxel, %zu bytes",
             st.bytes_per_voxel, st.classified_bytes);

    /* the same context, only a view change in the same principal axis */
    q = p;
    q.view[0] = cos(25 * M_PI / 180); q.view[2] = sin(25 * M_PI / 180);
    q.view[8] = -q.view[2];           q.view[10] = q.view[0];
    st = render(c, &q, img_b);
    tap_ok(!(st.rebuilt & (VP_BUILT_GRADIENT | VP_BUILT_NORMALS |
                           VP_BUILT_CLASSIFIED | VP_BUILT_OCTREE)),
           "a view change reclassifies nothing (rebuilt 0x%x)", st.rebuilt);
    vp_context_free(c);

    /* 2. inactive settings do not change the image */
    q = p;
    q.lights[0].dir[0] = -1; q.lights[0].dir[2] = 0.2f;
    q.ambient = 0.7f; q.specular = 0.9f; q.shininess = 3;
    tap_ok(same_image(&p, &q), "shading off: light, ambient, specular and "
           "shininess do not change a single bit");
    q = p;
    q.dc_front = 2.0f; q.dc_density = 3.0f;
    tap_ok(same_image(&p, &q), "depth cue off: its front and density do "
           "not change a single bit");
    q = p;
    q.color.n = 2;
    q.color.x[0] = 0;   q.color.rgb[0][0] = q.color.rgb[0][1] = q.color.rgb[0][2] = 1;
    q.color.x[1] = 255; q.color.rgb[1][0] = q.color.rgb[1][1] = q.color.rgb[1][2] = 1;
    tap_ok(same_image(&p, &q), "an explicit white colour ramp equals no "
           "colour ramp, bit for bit");
    c = new_ctx();
    st = render(c, &q, img_a);
    tap_ok(!(st.effects & VP_FX_COLOR), "a white ramp is not a colour "
           "effect (effects 0x%x)", st.effects);
    vp_context_free(c);

    /* 3. gradient opacity: active only when set; builds gradients only then */
    q = p;
    q.opacity_gradient.n = 2;
    q.opacity_gradient.x[0] = 0;  q.opacity_gradient.y[0] = 0;
    q.opacity_gradient.x[1] = 30; q.opacity_gradient.y[1] = 1;
    c = new_ctx();
    st = render(c, &q, img_a);
    tap_ok((st.effects & VP_FX_GRADIENT_OPACITY) &&
               (st.rebuilt & VP_BUILT_GRADIENT) &&
               !(st.rebuilt & VP_BUILT_NORMALS),
           "gradient opacity builds gradients but no normals (effects 0x%x "
           "rebuilt 0x%x)", st.effects, st.rebuilt);
    tap_ok(differ(&p, &q), "gradient opacity changes the image");
    vp_context_free(c);

    /* 4. shading: normals once, then a light change rebuilds only the
     * shade table */
    q = p;
    q.shading = 1;
    q.ambient = 0.2f; q.diffuse = 0.8f; q.specular = 0; q.shininess = 10;
    c = new_ctx();
    render(c, &p, img_a);           /* unshaded first */
    st = render(c, &q, img_a);      /* then shading switched on */
    st_shade = st;
    tap_ok((st.effects & VP_FX_SHADING) && !(st.effects & VP_FX_SPECULAR),
           "diffuse-only shading: shading active, specular not (0x%x)",
           st.effects);
    tap_ok((st.rebuilt & VP_BUILT_NORMALS) &&
               (st.rebuilt & VP_BUILT_SHADE_TABLE),
           "switching shading on computes normals and the shade table "
           "(rebuilt 0x%x)", st.rebuilt);
    q.lights[0].dir[0] = 0.5f;
    st = render(c, &q, img_b);
    tap_ok(st.rebuilt == VP_BUILT_SHADE_TABLE,
           "a light change rebuilds only the shade table (rebuilt 0x%x)",
           st.rebuilt);
    st = render(c, &q, img_b);
    tap_ok(st.rebuilt == 0, "an unchanged frame rebuilds nothing (0x%x)",
           st.rebuilt);
    vp_context_free(c);
    tap_diag("diffuse shaded: %.2f bytes per classified voxel (unshaded "
             "grey %.2f)", st_shade.bytes_per_voxel, st_grey.bytes_per_voxel);
    tap_ok(st_grey.bytes_per_voxel < st_shade.bytes_per_voxel,
           "an unshaded voxel is smaller than a shaded one (%.2f < %.2f "
           "bytes)", st_grey.bytes_per_voxel, st_shade.bytes_per_voxel);
    {
        vp_params r = q;
        r.shininess = 100;          /* specular is 0: shininess is inert */
        tap_ok(same_image(&q, &r), "specular 0: shininess does not change "
               "a single bit");
    }

    /* 5. specular: active only with a specular coefficient */
    {
        vp_params r = q;
        r.specular = 0.5f;
        c = new_ctx();
        st = render(c, &r, img_a);
        tap_ok(st.effects & VP_FX_SPECULAR, "specular > 0 activates the "
               "specular term (0x%x)", st.effects);
        vp_context_free(c);
        tap_ok(differ(&q, &r), "the specular term changes the image");
    }

    /* 6. depth cue: active only when on */
    q = p;
    q.depthcue = 1; q.dc_front = 1; q.dc_density = 1.5f;
    c = new_ctx();
    st = render(c, &q, img_a);
    tap_ok((st.effects & VP_FX_DEPTHCUE) &&
               !(st.rebuilt & (VP_BUILT_GRADIENT | VP_BUILT_NORMALS)),
           "depth cue on: active, and needs no gradients or normals "
           "(effects 0x%x rebuilt 0x%x)", st.effects, st.rebuilt);
    vp_context_free(c);
    tap_ok(differ(&p, &q), "depth cueing changes the image");

    /* 7. the same holds on the octree and brute paths */
    {
        int m;
        for (m = VP_MODE_OCTREE; m <= VP_MODE_BRUTE; m++) {
            q = p;
            q.mode = m;
            c = new_ctx();
            st = render(c, &q, img_a);
            tap_ok(!(st.rebuilt & (VP_BUILT_GRADIENT | VP_BUILT_NORMALS)),
                   "%s path, unshaded: no gradients or normals (0x%x)",
                   m == VP_MODE_OCTREE ? "octree" : "brute", st.rebuilt);
            vp_context_free(c);
        }
    }
    return tap_done();
}
