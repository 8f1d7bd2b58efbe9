/*
 * vp_sums.c: a checksum of every output bit of the renderer over a fixed
 * set of scenes, for refactoring the hot paths: a change that must keep
 * the images bit-identical prints the same lines before and after.
 * Scenes: brainsmall.den (whole and one brick with its ghost border) in
 * every mode (classified, octree, brute, post) x colour (grey, coloured
 * light, colour ramp) x quality (slices per voxel 1, 2, 4; image scale
 * 1, 1.5) x shading and depth cue on and off x early termination on and
 * off, at views on all three principal axes (one frame after another in
 * one context, so the view switches and the reuse of derived data are
 * part of what is checked).  One line per scene: its settings and the
 * 64-bit FNV-1a hash of the float RGBA image.
 *
 *   vp_sums [-q] [-n]
 *
 * -q: a quarter of the scenes, for a quick look; -n: the nonempty-cell
 * bitmap on whatever the slice size (vp__nz_min_bytes 0; brainsmall's
 * slices are below VP_NZ_MIN_BYTES, so without -n the kernels visit every
 * pixel of a span): both must print the same lines.
 */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "vp.h"
#include "vp_internal.h"
#include "vptest.h"

#define BRAIN "/usr/share/doc/libvolpack1-dev/examples/brainsmall.den"

static uint64_t fnv(const float *px, size_t n)
{
    const unsigned char *b = (const unsigned char *)px;
    uint64_t h = 1469598103934665603ull;
    for (size_t i = 0; i < n * sizeof(float); i++)
        h = (h ^ b[i]) * 1099511628211ull;
    return h;
}

int main(int argc, char **argv)
{
    static const double views[][2] = {
        { 130, -15 }, { 30, 10 }, { 85, 60 }, { -60, -80 }, { 200, 5 }
    };
    static const int spvs[] = { 1, 2, 4 };
    static const float scales[] = { 1.0f, 1.5f };
    size_t dim[3] = { 128, 128, 84 }, n = 128 * 128 * 84;
    unsigned char *vol = malloc(n), *box = malloc(n);
    float *out = malloc((size_t)160 * 160 * 4 * sizeof(float));
    FILE *f = fopen(BRAIN, "rb");
    int quick = 0, force_nz = 0, scene = 0;
    for (int a = 1; a < argc; a++) {
        if (!strcmp(argv[a], "-q"))
            quick = 1;
        else if (!strcmp(argv[a], "-n"))
            force_nz = 1;
        else {
            fprintf(stderr, "vp_sums: unknown option '%s' (expected -q, -n)\n",
                    argv[a]);
            return 2;
        }
    }
    if (!vol || !box || !out || !f || fseek(f, 62, SEEK_SET) ||
        fread(vol, 1, n, f) != n) {
        fprintf(stderr, "vp_sums: cannot read '%s'\n", BRAIN);
        return 1;
    }
    fclose(f);
    for (int brick = 0; brick < 2; brick++)
    for (int mode = 0; mode < VP_MODE_COUNT; mode++)
    for (int col = 0; col < 3; col++)
    for (int q = 0; q < 3; q++)
    for (int sc = 0; sc < 2; sc++)
    for (int fx = 0; fx < 4; fx++) {
        vp_context *ctx;
        vp_brick b;
        vp_params p;
        if (quick && scene++ % 4)
            continue;
        memset(&b, 0, sizeof b);
        for (int d = 0; d < 3; d++) {
            b.dim[d] = b.hi[d] = b.ghi[d] = dim[d];
            if (brick) {    /* the upper-right octant-ish brick */
                b.lo[d] = dim[d] / 3;
                b.glo[d] = b.lo[d] - VP_GHOST;
            }
        }
        vptest_rendervolume(&p);
        p.width = p.height = 160;
        p.mode = mode;
        p.slices_per_voxel = spvs[q];
        p.image_scale = scales[sc];
        p.shading = !(fx & 1);
        p.depthcue = !(fx & 2);
        p.max_ray_opacity = fx == 3 ? 1.0f : 0.95f;
        if (col == 1) {
            p.lights[0].rgb[1] = 0.8f;
            p.lights[0].rgb[2] = 0.6f;
        } else if (col == 2) {
            p.color.n = 3;
            p.color.x[0] = 0;
            p.color.x[1] = 90;
            p.color.x[2] = 255;
            for (int c = 0; c < 3; c++) {
                p.color.rgb[0][c] = c == 0 ? 1.0f : 0.2f;
                p.color.rgb[1][c] = c == 1 ? 1.0f : 0.5f;
                p.color.rgb[2][c] = 1.0f;
            }
        }
        {
            /* the stored box, contiguous */
            size_t sx = b.ghi[0] - b.glo[0], sy = b.ghi[1] - b.glo[1];
            for (size_t z = b.glo[2]; z < b.ghi[2]; z++)
                for (size_t y = b.glo[1]; y < b.ghi[1]; y++)
                    memcpy(&box[((z - b.glo[2]) * sy + y - b.glo[1]) * sx],
                           &vol[(z * dim[1] + y) * dim[0] + b.glo[0]], sx);
        }
        ctx = vp_context_new();
        if (ctx && force_nz)
            vp__nz_min_bytes(ctx, 0);
        if (!ctx || vp_volume_set(ctx, &b, VP_TYPE_UINT8, box)) {
            fprintf(stderr, "vp_sums: %s\n", ctx ? vp_error(ctx) : "no memory");
            return 1;
        }
        printf("brick %d mode %d colour %d spv %d scale %.1f shade %d "
               "cue %d maxop %.2f:", brick, mode, col, p.slices_per_voxel,
               (double)p.image_scale, p.shading, p.depthcue,
               (double)p.max_ray_opacity);
        for (size_t v = 0; v < sizeof views / sizeof views[0]; v++) {
            vp_view_identity(p.view);
            vp_view_rotate(p.view, 1, views[v][0]);
            vp_view_rotate(p.view, 0, views[v][1]);
            if (vp_params_set(ctx, &p) || vp_render(ctx, out)) {
                fprintf(stderr, "vp_sums: %s\n", vp_error(ctx));
                return 1;
            }
            printf(" %016llx", (unsigned long long)fnv(out, (size_t)160 *
                                                           160 * 4));
        }
        printf("\n");
        vp_context_free(ctx);
    }
    free(vol);
    free(box);
    free(out);
    return 0;
}
