/*
 * ref.h: the reference renderer, a slow and simple ray caster in double
 * precision that the tests and benchmarks hold our shear-warp renderer
 * (volpack/, Lacroute & Levoy 1994) against.  It shares no code with
 * volpack/: it reads only the plain data types of vp.h (vp_params,
 * vp_ramp, ...) and follows the conventions written at the top of vp.h.
 *
 * Who calls it: tests/unit/test_ref.c (closed-form validation),
 * tests/unit/test_hard.c, tests/bench/ and bin/refrender.
 *
 * The model (what "the exact image" means for this project):
 *  - One parallel ray per pixel centre, along eye -z.  Pixel (col, row),
 *    rows top first, has eye coordinates
 *        x = (col + 0.5 - W/2 - tx*W) * s,  y = (H/2 - row - 0.5 - ty*W) * s
 *    with s = 1 / (zoom * min(W, H)) eye units per pixel.  tx and ty are
 *    both in image WIDTHS (vp.h: "image-plane shift in image widths"),
 *    +tx moves the volume right, +ty moves it up.
 *  - World: o->xform maps voxel (index) coordinates to world, w = M i +
 *    t (identity by default).  The view sees the framed world
 *        f = (w - c) / E,  c = M (dim - 1) / 2 + t,
 *        E = max over world axes r of sum_a |M[r][a]| dim[a]
 *    (the box of voxel cells [-0.5, dim-0.5] spans [-0.5, 0.5] along its
 *    largest world extent; for the identity: voxel = f * max(dim) +
 *    (dim - 1) / 2).  eye = view * f (4x4, row-major; any invertible
 *    affine matrix, rotation and scale included).
 *  - The volume occupies the cell box [-0.5, dim-0.5]^3 (voxel coords);
 *    outside it nothing contributes.  Inside, the scalar is the trilinear
 *    interpolant of the voxels with positions clamped to [0, dim-1] (so
 *    the half cell beyond the outer voxel centres repeats the face, and a
 *    constant volume of n voxels along the ray is n voxel lengths thick,
 *    as n shear-warp slices are).
 *  - Gradient: central differences (v[i+1] - v[i-1]) / 2 at each voxel,
 *    indices clamped at the faces (so a face voxel gets half the one-
 *    sided difference and a constant volume has zero gradient), then
 *    trilinearly interpolated like the scalar, then taken to world space
 *    by the inverse transpose of M: data units per world unit (for the
 *    identity and uint8: at most 255*sqrt(3)/2 = 220.8, VolPack's 221).
 *  - Post-classification at every sample: opacity = opacity_scalar(v) *
 *    opacity_gradient(|g|) (the second factor 1 when that ramp has n 0);
 *    colour = color(v) (white when n 0).  Ramps are piecewise linear and
 *    clamp to their end values outside [x0, x(n-1)].  Opacities are per
 *    unit world length: a sample spaced h world units apart has opacity
 *    1 - (1 - a)^h (exact correction), i.e. extinction -ln(1 - a).
 *  - Shading (p->shading == 1), per sample, in eye coordinates:
 *        N = -normalize(inverse-transpose(linear part of view) * g_world)
 *    (pointing from dense to less dense, toward the viewer on a front
 *    face), V = (0,0,1), L = normalize(light dir), H = normalize(L + V),
 *        rgb = ambient + colour * sum_l diffuse * max(0, N.L) * light_l
 *              + specular * sum_l max(0, N.H)^shininess * light_l
 *    With two_sided, |N.L| and |N.H| replace max(0, ...) (a surface is
 *    lit from both sides).  Where the gradient is zero (flat regions) N
 *    is undefined and only the ambient term remains.  Shading off: rgb =
 *    colour.  Results are not clamped.
 *  - Depth cueing (VolPack, man vpSetDepthCueing: T = front *
 *    exp(-density * depth), depth 0 at the front clipping plane and 1 at
 *    the back one; VolPack's default window has its depth planes at eye
 *    z = +-0.5): depth = 0.5 - z_eye, i.e. 0 at the front face and 1 at
 *    the back face of the unit world cube for the identity view; it may
 *    be negative or exceed 1 for rotated views.  T multiplies rgb, not
 *    opacity.
 *  - Samples at the midpoints of steps of `step` world lengths from the
 *    ray's entry into the cell box; the last, shorter step is sampled at
 *    its own midpoint with its own length (composite midpoint rule), so a
 *    constant region is integrated exactly at any step.
 *  - Premultiplied front-to-back accumulation, C += (1-A)*a*rgb, A +=
 *    (1-A)*a, in double; no early termination and min_opacity is ignored
 *    unless ref_opts asks for them (the reference is the limit those
 *    accelerations approximate).
 *
 * Comparing with VolPack (measured with libvolpack1 1.0b3, see
 * test_ref.c): VolPack stores image rows bottom first; its world is
 * (i - n/2) / max(n), half a voxel off ours; its eye frame is mirrored in
 * z (it sees low eye z first, depth = z + 0.5) and vpRotate turns the
 * other way.  A VolPack view made of vpRotate calls (VP_CONCAT_LEFT)
 * equals our view  R * diag(1, 1, -1) * translate(-0.5 / max(n) in x, y,
 * z)  with R built from the same rotations by ref_rotate, rows flipped;
 * the reference then matches VolPack to 37-40 dB on brainsmall.
 */
#ifndef REF_H
#define REF_H

#include <stddef.h>
#include "vp.h"

/* Options of one reference render. */
typedef struct ref_opts {
    double step;            /* sample spacing, world lengths, > 0 (voxel
                               lengths for the identity transform) */
    double xform[12];       /* index -> world, row-major 3x4 (vp.h's
                               vp_volume_xform_set); identity by default */
    int use_min_opacity;    /* 1: drop samples with opacity <= min_opacity */
    int use_max_ray;        /* 1: stop a ray at A >= max_ray_opacity */
    int threads;            /* 0: one per online CPU (at most 8) */
} ref_opts;

/* Fill o with step 0.25, the identity transform, no accelerations,
 * automatic threads. */
void ref_opts_default(ref_opts *o);

/* A scalar field in voxel coordinates: returns the value at pos and, when
 * grad is not NULL, its gradient (data units per voxel) in grad.  Called
 * from several threads at once, so it must not modify shared state. */
typedef double (*ref_field_fn)(void *user, const double pos[3],
                               double grad[3]);

/* ---- ref.c ---- */

/* Render the voxels (dim[0]*dim[1]*dim[2] of the given vp_type, x
 * fastest; BORROWED for the call) with p's classification, shading and
 * view into rgba_out (p->width * p->height * 4 doubles, premultiplied
 * RGBA, rows top first), sampling every `step` voxel lengths.  Returns 0,
 * VP_ERR_BAD_VALUE (bad step, dims, type, ramps, image size, zoom or a
 * singular view; message in err), VP_ERR_DATA (NaN/Inf in float voxels)
 * or VP_ERR_NOMEM. */
int ref_render(double *rgba_out, const vp_params *p, const void *voxels,
               int type, const size_t dim[3], double step, char *err,
               size_t errlen);

/* As ref_render with all options. */
int ref_render_opts(double *rgba_out, const vp_params *p,
                    const void *voxels, int type, const size_t dim[3],
                    const ref_opts *o, char *err, size_t errlen);

/* As ref_render_opts for an analytic field fn (user passed through) on
 * the cell box of a volume of dimensions dim (which also sets the world
 * scale), instead of interpolated voxels. */
int ref_render_field(double *rgba_out, const vp_params *p, ref_field_fn fn,
                     void *user, const size_t dim[3], const ref_opts *o,
                     char *err, size_t errlen);

/* Evaluate a piecewise-linear ramp at x (clamped at the ends; 0 when
 * r->n is 0). */
double ref_ramp_eval(const vp_ramp *r, double x);

/* Error of an image (float, e.g. our renderer's) against a reference
 * (double), both n_px pixels of 4 channels; every channel counts.  Any
 * output pointer may be NULL.  rmse and max_abs are in intensity units
 * (0..1); psnr = 20 log10(1 / rmse) dB (1000 when rmse is 0).  Returns
 * the number of non-finite values found in img (they count as error 1). */
size_t ref_image_compare(const float *img, const double *ref, size_t n_px,
                         double *rmse, double *max_abs, double *psnr);

/* Pre-multiply the row-major 4x4 matrix m by a rotation of deg degrees
 * about the x, y or z axis (axis 0, 1, 2): m = R * m, i.e. rotate the
 * object in eye coordinates (right-handed, counter-clockwise looking
 * down the axis toward the origin). */
void ref_rotate(double m[16], int axis, double deg);

/* Set m to the identity. */
void ref_identity(double m[16]);

#endif
