/*
 * vptest.h: scene settings shared by the tests and benchmarks that
 * compare our renderer with VolPack.
 */
#ifndef VPTEST_H
#define VPTEST_H

#include "vp.h"

/* p = defaults + the classification, shading, light and depth cue of
 * VolPack's rendervolume example (density ramp 0:0 24:1 255:1, gradient
 * ramp 0:0 5:0 20:1 221:1, min voxel opacity 0.05, max ray opacity 0.95,
 * Phong 0.18 0.35 0.39 10, one white light toward (0.3, 0.3, 1), depth
 * cue 1.4 1.5) and its view: rotate y 130, then x -15. */
static inline void vptest_rendervolume(vp_params *p)
{
    static const float sx[3] = {0, 24, 255}, sy[3] = {0, 1, 1};
    static const float gx[4] = {0, 5, 20, 221}, gy[4] = {0, 0, 1, 1};
    int i;

    vp_params_default(p);
    p->opacity_scalar.n = 3;
    for (i = 0; i < 3; i++) {
        p->opacity_scalar.x[i] = sx[i];
        p->opacity_scalar.y[i] = sy[i];
    }
    p->opacity_gradient.n = 4;
    for (i = 0; i < 4; i++) {
        p->opacity_gradient.x[i] = gx[i];
        p->opacity_gradient.y[i] = gy[i];
    }
    p->min_opacity = 0.05f;
    p->max_ray_opacity = 0.95f;
    p->shading = 1;
    p->ambient = 0.18f;
    p->diffuse = 0.35f;
    p->specular = 0.39f;
    p->shininess = 10.0f;
    p->nlights = 1;
    p->lights[0].dir[0] = 0.3f;
    p->lights[0].dir[1] = 0.3f;
    p->lights[0].dir[2] = 1.0f;
    p->lights[0].rgb[0] = p->lights[0].rgb[1] = p->lights[0].rgb[2] = 1;
    p->depthcue = 1;
    p->dc_front = 1.4f;
    p->dc_density = 1.5f;
    vp_view_identity(p->view);
    vp_view_rotate(p->view, 1, 130);
    vp_view_rotate(p->view, 0, -15);
}

#endif
