/*
 * vp.h: public interface of our shear-warp volume renderer.
 *
 * Algorithm: P. Lacroute and M. Levoy, "Fast Volume Rendering Using a
 * Shear-Warp Factorization of the Viewing Transformation", SIGGRAPH 1994,
 * and Lacroute's thesis (Stanford, 1995).  The view is factored into a
 * shear of the volume slices along the principal viewing axis and a 2D
 * warp; slices are composited front to back into an intermediate image in
 * sheared space, which is then warped once to the final image.
 *
 * Who calls it: the slaves (common/pe.c), the single-process renderer
 * (master/vprender.c), tests and benchmarks.  No PVM, no libpng here.
 *
 * Conventions (every module relies on them):
 *  - Voxel (object) coordinates: x fastest, then y, then z; voxel centres
 *    at integer positions 0..dim-1.
 *  - World coordinates: the volume's index-to-world transform
 *    (vp_volume_xform_set; identity unless set) maps voxel (x, y, z) to
 *    world; world lengths are the data's units (millimetres for patient
 *    data, voxels for data without spacing).  For the view, world is
 *    centred on the volume (the world position of voxel (dim-1)/2) and
 *    scaled so the largest extent of the volume's box along a world axis
 *    spans [-0.5, 0.5] (VolPack's framing; a unit-spaced volume's largest
 *    dimension).  The display world frame (what vp_volfile_xform gives):
 *    x right, y up, +z toward the viewer in the default view; for patient
 *    data (VP_SPACE_LPS) that is x = patient's left, y = superior, +z =
 *    anterior, so the default view shows the patient from the front, head
 *    up; without orientation x, y, z are the index axes (times spacing).
 *  - The view matrix maps (framed) world to eye coordinates; eye x is
 *    right, eye y is up, eye +z points toward the viewer; the projection
 *    is parallel along -z.  At zoom 1 a unit of framed world length is
 *    the image width (square pixels; for non-square images the shorter
 *    side decides the span).
 *  - Opacities are per unit of world length (VolPack's per-voxel meaning
 *    for unit-spaced volumes): a sample spaced h world units from the
 *    next has opacity 1 - (1 - a)^h.  Gradient magnitudes (the gradient
 *    ramp's x) are in data units per unit world length: central
 *    differences divided by the spacing, through the direction matrix
 *    (world gradient = inverse transpose of the transform's linear part
 *    times the index gradient); normals are world-space normals.
 *  - Image rows are stored top row first (as PNG wants).
 *  - Images are float RGBA, premultiplied alpha, 0..1.
 *  - Light directions are given in eye coordinates (toward the light).
 *
 * Errors: every function that can fail returns 0 or a negative VP_ERR_*
 * code, and keeps the first error's message in the context
 * (vp_error()).  Nothing here prints or exits.
 */
#ifndef VP_H
#define VP_H

#include <stddef.h>
#include <stdint.h>

/* ---- error codes ---- */
enum {
    VP_OK = 0,
    VP_ERR_NOMEM = -1,      /* allocation failed */
    VP_ERR_BAD_VALUE = -2,  /* a parameter out of range */
    VP_ERR_IO = -3,         /* read error, truncated file */
    VP_ERR_FORMAT = -4,     /* bad or inconsistent file header */
    VP_ERR_STATE = -5,      /* call made before its inputs were set */
    VP_ERR_DATA = -6        /* NaN/Inf in float voxels */
};

/* ---- scalar types ---- */
enum vp_type {
    VP_TYPE_NONE = 0,
    VP_TYPE_UINT8,
    VP_TYPE_UINT16,
    VP_TYPE_FLOAT32,
    VP_TYPE_COUNT
};
size_t vp_type_size(int type);          /* bytes per voxel, 0 if invalid */
const char *vp_type_name(int type);     /* "uint8", ... or "none" */

/* Scalar types as stored in a file.  The first three have the numbers of
 * the renderer's types above (a VP_TYPE_* is a valid VP_FTYPE_*); the
 * others are delivered by vp_volfile_read() as float32 (see there). */
enum vp_ftype {
    VP_FTYPE_NONE = 0,
    VP_FTYPE_UINT8 = VP_TYPE_UINT8,
    VP_FTYPE_UINT16 = VP_TYPE_UINT16,
    VP_FTYPE_FLOAT32 = VP_TYPE_FLOAT32,
    VP_FTYPE_INT8,
    VP_FTYPE_INT16,
    VP_FTYPE_INT32,
    VP_FTYPE_UINT32,
    VP_FTYPE_FLOAT64,
    VP_FTYPE_COUNT
};
size_t vp_ftype_size(int ftype);        /* bytes per voxel, 0 if invalid */
const char *vp_ftype_name(int ftype);   /* "int16", ... or "none" */
/* The stored type named by s: our names (uint8, int16, float32, float64,
 * ...) and every NRRD type name ("short", "signed short int", "ushort",
 * "int16_t", "uchar", "signed char", "int", "uint", "double", "float",
 * ...), case-insensitive; VP_FTYPE_NONE when unknown. */
int vp_ftype_parse(const char *s);

#define VP_MAX_DIM 4096                 /* per axis */

/* ---- volume files (vp_io.c) ---- */
enum vp_format {
    VP_FMT_NONE = 0,
    VP_FMT_DEN,         /* VolPack .den, 62-byte header, uint8 */
    VP_FMT_RAW,         /* headerless, layout given by the user */
    VP_FMT_NRRD,        /* .nrrd (attached) or .nhdr (detached) */
    VP_FMT_NIFTI,       /* NIfTI-1/-2: .nii, .nii.gz, .hdr + .img[.gz] */
    VP_FMT_META,        /* MetaImage: .mha, .mhd + data file */
    VP_FMT_COUNT
};

/* What the world axes of a volume mean. */
enum vp_space {
    VP_SPACE_NONE = 0,  /* no orientation: world axes = index axes */
    VP_SPACE_LPS,       /* patient: +x left, +y posterior, +z superior
                           (RAS data is converted to LPS when read) */
    VP_SPACE_COUNT
};

/* Describes where and how the voxels of a volume are stored.  Filled by
 * vp_volfile_open() or vp_volfile_raw(); plain data, may be copied and
 * sent in a message (paths are inline). */
typedef struct vp_volfile {
    char path[1024];        /* the file the user named */
    char datapath[1024];    /* the file holding the voxels (.nhdr: detached) */
    int format;             /* enum vp_format */
    int type;               /* enum vp_type: as vp_volfile_read delivers */
    int file_type;          /* enum vp_ftype: as stored in datapath */
    int big_endian;         /* 1 when the stored multi-byte data is BE */
    int gzip;               /* enum vp_zip: how the data is compressed */
    uint64_t offset;        /* byte offset of the first voxel in datapath
                               (compressed: of the compressed stream) */
    uint64_t zoffset;       /* compressed: inflated bytes before the first
                               voxel (.nii.gz holds the header too) */
    double slope, inter;    /* data value = slope * stored + inter;
                               1, 0 when the file has no rescale */
    size_t dim[3];          /* x, y, z voxel counts, 1..VP_MAX_DIM */
    /* Index-to-world transform: the world position of voxel (i,j,k) is
     * origin + i*spacing[0]*dir[0] + j*spacing[1]*dir[1] + k*spacing[2]*dir[2].
     * World units are the file's (millimetres for patient data).  Without
     * information in the file: spacing 1, dir identity, origin 0,
     * space VP_SPACE_NONE. */
    double spacing[3];      /* voxel spacing along each index axis, > 0 */
    double dir[3][3];       /* dir[a]: unit world direction of index axis a */
    double origin[3];       /* world position of voxel (0,0,0) */
    int space;              /* enum vp_space: what the world axes mean */
} vp_volfile;

/* How the voxels are compressed (vp_volfile.gzip). */
enum vp_zip {
    VP_ZIP_NONE = 0,
    VP_ZIP_GZIP,        /* RFC 1952 (NRRD gzip, .nii.gz, .img.gz) */
    VP_ZIP_ZLIB,        /* RFC 1950 (MetaImage CompressedData) */
    VP_ZIP_COUNT
};

/* Set the transform of vf to the default (spacing 1, identity, origin 0,
 * VP_SPACE_NONE). */
void vp_volfile_geom_default(vp_volfile *vf);

/* Read the header of a .den, NRRD (.nrrd, .nhdr), NIfTI-1/-2 (.nii,
 * .nii.gz, .hdr/.img, .img.gz) or MetaImage (.mha, .mhd) file (chosen by
 * content and name), check it against the file size and fill vf,
 * including the index-to-world transform (patient data in LPS: RAS
 * headers, and NIfTI always, are converted by negating world x and y).
 * NIfTI: sform when sform_code > 0, else qform when qform_code > 0, else
 * pixdim only; scl_slope (0 = none) and scl_inter are applied.  On
 * error, fills err with a message naming the file, the field, the bad
 * value and what was expected, and returns VP_ERR_*. */
int vp_volfile_open(vp_volfile *vf, const char *path, char *err, size_t errlen);

/* Describe a raw file: dims, stored type (enum vp_ftype; every VP_TYPE_*
 * is one), endianness (0 = little), header skip.  Checks that the file
 * exists and is large enough. */
int vp_volfile_raw(vp_volfile *vf, const char *path, const size_t dim[3],
                   int ftype, int big_endian, uint64_t skip,
                   char *err, size_t errlen);

/* Read the box [lo, hi) (voxel coords, clipped by the caller to the
 * volume) into out, x fastest, as vf->type in host byte order.  uint8,
 * uint16 and float32 without rescale come as stored; int8, int16, int32,
 * uint32, float64 and rescaled data come as float32 holding the values
 * in the data's own units (slope * stored + inter): exact for 8- and
 * 16-bit integers; int32/uint32 beyond 2^24 round to the nearest float;
 * a value outside the float range is refused naming the voxel.  Reads
 * only the rows it needs (compressed data is streamed from its start).
 * Float data holding NaN or Inf is rejected with VP_ERR_DATA naming the
 * first bad voxel. */
int vp_volfile_read(const vp_volfile *vf, const size_t lo[3],
                    const size_t hi[3], void *out, char *err, size_t errlen);

/* ---- rendering parameters ---- */
#define VP_MAX_RAMP 64
#define VP_MAX_LIGHTS 8

typedef struct vp_ramp {        /* piecewise-linear y(x), x increasing */
    int n;                      /* points, 0 = not set */
    float x[VP_MAX_RAMP];       /* data units (scalar), or data units per
                                   world unit (gradient magnitude) */
    float y[VP_MAX_RAMP];       /* opacity 0..1 */
} vp_ramp;

typedef struct vp_color_ramp {  /* piecewise-linear rgb(x) */
    int n;                      /* points, 0 = white everywhere */
    float x[VP_MAX_RAMP];       /* scalar, increasing */
    float rgb[VP_MAX_RAMP][3];  /* 0..1 */
} vp_color_ramp;

typedef struct vp_light {
    float dir[3];               /* toward the light, eye coords, any length */
    float rgb[3];               /* 0..1 */
} vp_light;

enum vp_mode {
    VP_MODE_CLASSIFIED = 0,     /* RLE classified volume, 3 axis copies */
    VP_MODE_OCTREE,             /* min-max octree, classify on the fly */
    VP_MODE_BRUTE,              /* every voxel, simplest correct path */
    VP_MODE_POST,               /* post-classified: interpolate the scalar
                                   and its gradient, then classify and
                                   shade every sample (sharper, slower;
                                   no empty-space skipping) */
    VP_MODE_COUNT
};

/* Everything a frame depends on besides the voxels.  Plain data: the
 * scene parser fills it, the master sends it, vp_params_set() copies it
 * and works out what changed. */
typedef struct vp_params {
    /* classification */
    vp_ramp opacity_scalar;     /* n >= 2 required */
    vp_ramp opacity_gradient;   /* n == 0: no gradient term */
    vp_color_ramp color;        /* n == 0: white */
    float min_opacity;          /* voxels with opacity <= this are dropped */
    float max_ray_opacity;      /* early ray termination, (0, 1] */
    /* shading */
    int shading;                /* 0 = off (emission = colour), 1 = phong */
    float ambient, diffuse, specular, shininess;
    int two_sided;              /* 1: light both sides of a surface */
    int nlights;                /* 0..VP_MAX_LIGHTS */
    vp_light lights[VP_MAX_LIGHTS];
    int depthcue;               /* 0 = off */
    float dc_front, dc_density; /* front * exp(-density * depth) */
    /* quality and path */
    int slices_per_voxel;       /* 1 (VolPack), 2 or 4 */
    float image_scale;          /* intermediate image resolution, 1 = voxel
                                   (the finer in-slice spacing: a coarser
                                   axis gets more pixels a voxel) */
    int mode;                   /* enum vp_mode */
    float max_anisotropy;       /* pre-classified modes: an axis whose
                                   spacing is more than this times the
                                   finest is refined by k = ceil(ratio /
                                   max_anisotropy), at most 16, before
                                   classification (the data linearly
                                   interpolated to k float samples a
                                   voxel over the same box: 4 k bytes a
                                   voxel more, k times the classification
                                   work; vp_refine.c); 0 = never.  Brick
                                   coordinates in every call stay the
                                   caller's voxels. */
    /* view */
    double view[16];            /* framed world -> eye rotation/scale,
                                   row-major (see "World coordinates") */
    double zoom;                /* > 0, 1 = largest world extent spans
                                   the image */
    double tx, ty;              /* image-plane shift in image widths */
    int width, height;          /* final image, 1..8192 */
    float background[3];        /* for RGB output by the caller */
} vp_params;

/* Evaluate a ramp at x: piecewise linear between its points, clamped to
 * the end values outside [x[0], x[n-1]]; 1 when the ramp has no points
 * (an unset gradient ramp is no gradient term).  The one evaluator every
 * render path and the k-d balance use (vp_classify.c). */
float vp_ramp_eval(const vp_ramp *r, float x);

/* Fill p with defaults: opacity ramp 0..max -> 0..1 linear over
 * [0, 255], no gradient term, white, min 0, max ray 1, shading off,
 * one white light (0,0,1), no depth cue, quality 1 1, classified,
 * identity view, zoom 1, 256x256, black. */
void vp_params_default(vp_params *p);

/* ---- the settings table (vp_settings.c) ---- */
/* Every field of vp_params is one entry: its name, type, valid range,
 * default, the derived data a change invalidates and the part of a frame
 * it belongs to.  The renderer's check (vp_params_check, vp_params_set),
 * the scene parser's ranges (common/scene.c) and the frame message's
 * encoding and check (common/msg.c) all read this table, so a range is
 * written once.  tests/unit/test_settings.c walks it. */
enum vp_set_type {
    VP_SET_INT = 0,             /* int[count] */
    VP_SET_FLOAT,               /* float[count] */
    VP_SET_DOUBLE,              /* double[count] */
    VP_SET_RAMP,                /* vp_ramp; min..max = point count */
    VP_SET_COLOR_RAMP,          /* vp_color_ramp; min..max = point count */
    VP_SET_LIGHTS,              /* nlights + lights[]; min..max = count */
    VP_SET_VIEW,                /* double[16], finite, nonsingular */
    VP_SET_TYPE_COUNT
};

enum {                          /* vp_setting.flags */
    VP_SET_MIN_OPEN = 1u << 0,  /* min itself is out of range */
    VP_SET_MAX_OPEN = 1u << 1,  /* max itself is out of range */
    VP_SET_POW2 = 1u << 2       /* only powers of two in min..max */
};

enum {                          /* vp_setting.stages */
    VP_STAGE_CLASSIFY = 1u << 0,    /* classification tables, classified
                                       volumes, octree leaves */
    VP_STAGE_SHADE = 1u << 1,       /* the shading table */
    VP_STAGE_VIEW = 1u << 2         /* factored view, intermediate image */
};

enum {                          /* vp_setting.part */
    VP_PART_VIEW = 1u << 0,     /* where the frame is seen from, its size */
    VP_PART_TF = 1u << 1        /* classification, shading, quality, path */
};

typedef struct vp_setting {
    const char *name;           /* the vp_params field ("slices_per_voxel") */
    int type;                   /* enum vp_set_type */
    size_t offset;              /* offsetof(vp_params, field) */
    size_t size;                /* bytes of the field (compared for
                                   changes) */
    int count;                  /* values of a numeric field (3: an RGB) */
    double min, max;            /* valid range (a count for the compound
                                   types) */
    unsigned flags;             /* VP_SET_MIN_OPEN | MAX_OPEN | POW2 */
    double def;                 /* default of a numeric field */
    const char *const *words;   /* NULL, or the names of values 0..max
                                   (the scene's words for an enum) */
    unsigned stages;            /* VP_STAGE_* a change invalidates (0: read
                                   by compositing or the caller only) */
    unsigned part;              /* VP_PART_* */
    double vmin, vmax;          /* compound types: the range of each
                                   point's opacity or colour component, of
                                   each light's colour component */
    unsigned effect;            /* the VP_FX_* bit the setting calls for
                                   when it is on (0: none); on means a
                                   number not 0, a ramp with points, a
                                   colour ramp that is not one grey */
    unsigned effect_needs;      /* VP_FX_* bits that must be on as well
                                   (specular needs shading) */
} vp_setting;

/* The table; *n receives its length. */
const vp_setting *vp_settings(size_t *n);
/* The entry of a field name, NULL if none. */
const vp_setting *vp_setting_find(const char *name);
/* Value i (< count) of a numeric entry in p, as a double. */
double vp_setting_get(const vp_setting *s, const vp_params *p, int i);
/* Store v (converted to the field's type) as value i of p. */
void vp_setting_put(const vp_setting *s, vp_params *p, int i, double v);
/* The valid values as text: "1..8192", "(0, 1]", "1, 2 or 4",
 * "classified, octree, brute or post". */
void vp_setting_expect(const vp_setting *s, char *buf, size_t len);
/* 0 if v is a valid value of the numeric entry s; otherwise
 * VP_ERR_BAD_VALUE and "bad value for 'NAME': V (expected ...)" in err. */
int vp_setting_check(const vp_setting *s, double v, char *err,
                     size_t errlen);

/* ---- the context ---- */
typedef struct vp_context vp_context;

vp_context *vp_context_new(void);               /* NULL on no memory */
void vp_context_free(vp_context *ctx);          /* NULL-safe */
/* Which classified copies mode classified builds when it (re)classifies:
 * all != 0 (the default) all three principal axes at once, as VolPack
 * does, so that no later view waits for one; 0 each axis when a view
 * first needs it (one copy's time and memory for a single view). */
void vp_classify_axes_set(vp_context *ctx, int all);
const char *vp_error(const vp_context *ctx);    /* "" when no error */
int vp_errcode(const vp_context *ctx);

/* Set the volume: the global dimensions and type, the brick this context
 * owns, [lo, hi), and the voxels of the stored box [glo, ghi) which
 * contains the owned brick plus a ghost border (1 voxel where the volume
 * continues; clipped at the volume's faces).  voxels is BORROWED: it must
 * stay valid and unchanged until the next vp_volume_set or free.  For a
 * whole volume pass lo = glo = 0, hi = ghi = dim.  Invalidates all
 * derived data. */
typedef struct vp_brick {
    size_t dim[3];      /* global volume dims */
    size_t lo[3];       /* owned brick, global voxel coords */
    size_t hi[3];
    size_t glo[3];      /* stored box incl. ghost border */
    size_t ghi[3];
} vp_brick;
int vp_volume_set(vp_context *ctx, const vp_brick *b, int type,
                  const void *voxels);
/* Ghost border (voxels on each side, clipped at the volume's faces) that
 * makes a brick's render exactly match its part of the whole-volume
 * render: samples read voxels [lo, hi+1) and their central-difference
 * gradients one more on each side.  A thinner border still renders, with
 * one-sided gradients at the brick's faces. */
#define VP_GHOST 2

/* Set the index-to-world transform of the volume: world = m * (x, y, z,
 * 1), m row-major 3x4, its columns 0..2 the world vectors of one voxel
 * step along x, y, z (spacing times direction), column 3 the world
 * position of voxel (0,0,0).  Every brick of a volume must get the same
 * transform.  vp_volume_set resets it to the identity, so call this after
 * it.  The k-d split and the bricks stay in index space; the view
 * factorisation works in index space with view * framing * m (VolPack's
 * model matrix).  Errors: VP_ERR_BAD_VALUE (non-finite or singular m,
 * the message names the entry); VP_ERR_STATE before vp_volume_set. */
int vp_volume_xform_set(vp_context *ctx, const double m[12]);

/* Composite only the samples owned by [lo, hi), a box inside the owned
 * box given to vp_volume_set (which it resets to), without classifying
 * anything again: a brick that holds more than it owns can hand samples
 * to its neighbour, or take them, from one frame to the next (the k-d
 * cuts move with the measured render times, common/kd.h).  The image
 * is the one a brick owning [lo, hi) renders.  Errors: VP_ERR_BAD_VALUE
 * (the box is empty or leaves the owned box); VP_ERR_STATE before
 * vp_volume_set. */
int vp_brick_own(vp_context *ctx, const size_t lo[3], const size_t hi[3]);

/* The direction toward the viewer in voxel (index) coordinates for the
 * current view, unit length in index space (for ordering bricks of a k-d
 * split: the brick whose side faces this direction is in front). */
int vp_view_toward(vp_context *ctx, double d[3]);

/* The renderer's own check of a parameter set, without a context: walks
 * the settings table (vp_settings.c); 0, or VP_ERR_* with a message
 * naming the field, the bad value and the valid range in err.
 * vp_params_set runs the same check; the scene parser calls this after
 * every line and msg_unpack_frame on every frame, so a setting the
 * renderer would refuse is refused at its scene line, before anything is
 * spawned. */
int vp_params_check(const vp_params *p, char *err, size_t errlen);

/* The VP_FX_* effects p calls for, from the table's effect entries
 * (vp_stats.effects of a frame rendered with p). */
unsigned vp_params_effects(const vp_params *p);

/* Copy the parameters, validating them (ramps increasing, ranges), and
 * invalidate only the derived data that depends on what changed (a view
 * change keeps the classified volume; a light change keeps the normals).
 * On error the context keeps its previous parameters. */
int vp_params_set(vp_context *ctx, const vp_params *p);

/* ---- the intermediate image, shared by all bricks of a frame ---- */
/* Every brick of the same volume and view renders into the same sheared
 * frame of size w x h; compositing bricks' intermediate images with the
 * "over" operator in visibility order, then warping once, gives the
 * whole-volume image up to float rounding. */
typedef struct vp_interm {
    int w, h;           /* full intermediate frame size */
    int x0, y0, x1, y1; /* bounding box of non-empty pixels, [x0,x1) */
    float *rgba;        /* w*h*4, premultiplied; OWNED by the context */
    size_t max_px;      /* the largest w*h of any view direction at this
                           image scale: a copy reserved for it once is
                           never moved over an orbit (a moved block pays
                           its first touches again) */
} vp_interm;

/* Render the context's brick into its intermediate image.  The returned
 * vp_interm points into the context and stays valid until the next
 * render or free; it is read-only (the next render clears only what
 * this one wrote). */
int vp_render_interm(vp_context *ctx, vp_interm *out);

/* vp_render_interm without making the context's image RGBA: a grey
 * frame stays in (luminance, alpha) pairs, and out->rgba is NULL (the
 * frame and its box are set); vp_interm_copy then gives the RGBA image.
 * For the parallel renderer's PEs, which copy the image anyway: the
 * whole-frame expansion cost each PE as much as the whole volume's. */
int vp_render_interm_keep(vp_context *ctx, vp_interm *out);

/* The intermediate image of this context's last render (w x h, as that
 * render's vp_interm) as premultiplied RGBA into dst (w*h*4 floats): the
 * box's pixels, zero elsewhere; a grey frame is expanded within the box
 * only.  Errors: VP_ERR_BAD_VALUE (no render yet, another size, dst
 * NULL). */
int vp_interm_copy(vp_context *ctx, float *dst, int w, int h);

/* The intermediate frame geometry for the current view (same for every
 * brick); does not render. */
int vp_interm_size(vp_context *ctx, int *w, int *h);

/* Warp an intermediate image (of this view) to the final image:
 * out is width*height*4 floats, premultiplied RGBA, rows top first. */
int vp_warp(vp_context *ctx, const float *interm_rgba, int w, int h,
            float *out);

/* Render the whole brick straight to the final image (interm + warp). */
int vp_render(vp_context *ctx, float *out);

/* vp_render a band of rows at a time, for a caller that keeps the
 * frame in another form (8 bits for a PNG, say) and so needs no float
 * frame (4 MB at 512^2, against 256 KB for VolPack's 8-bit grey image):
 * after compositing, each band of `rows` final rows (the last may be
 * shorter) is warped into a buffer the context owns, and band(arg, y0,
 * y1, rgba) receives rows [y0, y1), rgba holding what vp_render writes
 * in them, valid during the call.  A non-zero return from band stops
 * the frame and is returned as it is (the context records no error);
 * otherwise 0 or VP_ERR_* as vp_render. */
typedef int (*vp_band_fn)(void *arg, int y0, int y1, const float *rgba);
/* rows a band: 16 rows 1024 wide are 256 KB of floats, still in the
 * cache when the band function reads them */
#define VP_BAND_ROWS 16
int vp_render_bands(vp_context *ctx, int rows, vp_band_fn band, void *arg);

/* vp_warp a band of rows at a time, as vp_render_bands does (the same
 * band function and returns), from an intermediate image of this view
 * (the context's own, or one composited from bricks'). */
int vp_warp_bands(vp_context *ctx, const float *interm_rgba, int w, int h,
                  int rows, vp_band_fn band, void *arg);

/* Visibility order of bricks for the current view: a brick with a smaller
 * key lies in front of one with a larger key.  Defined for bricks from a
 * k-d split: for two disjoint boxes it orders them front to back along
 * the principal viewing axis and the shear direction. */
/* Exact for two boxes that share their extents on the other two
 * axes, i.e. the two halves of a k-d split node; for the leaves of a
 * deeper k-d tree, order by traversing the tree and putting, at every
 * node, the child with the smaller key in front (a single sort of the
 * leaves by key can be wrong when leaves differ in size), or use
 * vp_brick_order below, which needs no tree. */
double vp_brick_order_key(vp_context *ctx, const size_t lo[3],
                          const size_t hi[3]);

/* Exact visibility order of n bricks [lo[q], hi[q]) for the current view,
 * with no tree needed: order[0..n) receives the brick indices front to
 * back.  The bricks must form a k-d (guillotine) partition of some box,
 * as the leaves of any k-d split do: the order is rebuilt by finding a
 * plane that cuts through no brick, putting the side the rays enter
 * first in front, and recursing.  Errors: VP_ERR_BAD_VALUE when no such
 * plane exists (bricks overlap, or a non-guillotine arrangement), with
 * the two bricks named in vp_error(); VP_ERR_NOMEM; VP_ERR_STATE without
 * a volume and parameters. */
int vp_brick_order(vp_context *ctx, int n, const size_t (*lo)[3],
                   const size_t (*hi)[3], int *order);

/* "over" for premultiplied RGBA float images: front = front over back
 * on the box [x0,x1)x[y0,y1) of two w-wide images. */
void vp_over(float *front, const float *back, int w, int x0, int y0,
             int x1, int y1);

/* ---- statistics of the last render (for --stats and benchmarks) ---- */
typedef struct vp_stats {
    double classify_ms;     /* building classified / octree data */
    double shade_ms;        /* shading tables */
    double composite_ms;    /* slices into the intermediate image */
    double warp_ms;
    size_t classified_bytes;    /* memory of the classified volume */
    double bytes_per_voxel;     /* classified bytes / non-empty voxels
                                   summed over the axis copies (bytes
                                   per voxel of one copy) */
    size_t nonempty_voxels;     /* voxels above min_opacity in the brick
                                   (classified and brute paths; 0 on the
                                   octree and post paths, which never
                                   classify voxels: use vp_count_nonempty) */
    size_t shaded_voxels;       /* voxels the classified and octree fills
                                   shaded this frame (not those only opaque
                                   pixels or other bricks' pixels read) */
    unsigned rebuilt;           /* VP_BUILT_* bits built this frame */
    unsigned effects;           /* VP_FX_* bits active this frame */
} vp_stats;

enum {
    VP_BUILT_GRADIENT = 1u << 0,
    VP_BUILT_NORMALS = 1u << 1,
    VP_BUILT_CLASSIFIED = 1u << 2,
    VP_BUILT_OCTREE = 1u << 3,
    VP_BUILT_SHADE_TABLE = 1u << 4
};
enum {
    VP_FX_GRADIENT_OPACITY = 1u << 0,
    VP_FX_SHADING = 1u << 1,
    VP_FX_SPECULAR = 1u << 2,
    VP_FX_COLOR = 1u << 3,
    VP_FX_DEPTHCUE = 1u << 4
};
void vp_stats_get(const vp_context *ctx, vp_stats *st);

/* Names of the set bits, joined by '+' ("shading+specular"), or "none";
 * no commas, so they fit a CSV column (vp_names.c). */
void vp_effects_names(unsigned effects, char *buf, size_t len);
void vp_built_names(unsigned rebuilt, char *buf, size_t len);

/* Count voxels whose classified opacity exceeds min_opacity in the box
 * [lo, hi) of the stored voxels (for k-d load balancing). */
int vp_count_nonempty(vp_context *ctx, const size_t lo[3], const size_t hi[3],
                      size_t *count);

/* ---- view matrices (vp_matrix.c) ---- */
/* m = identity. */
void vp_view_identity(double m[16]);
/* The display transform of a volume file (for vp_volume_xform_set): its
 * index-to-world map (spacing, dir, origin), for VP_SPACE_LPS data turned
 * into the display world frame x = left, y = superior, z = anterior
 * (world_display = (x_lps, z_lps, -y_lps)), so that the identity view
 * shows the patient from the front, head up (the 3D view of medical
 * viewers); VP_SPACE_NONE: index axes times spacing through dir. */
void vp_volfile_xform(const vp_volfile *vf, double m[12]);

/* m = R(axis, deg) * m: rotate about world axis 0 (x), 1 (y) or 2 (z) by
 * deg degrees (right-handed), acting after the rotations already in m, so
 * successive calls compose in the order given.  Multiples of 90 degrees
 * are exact. */
void vp_view_rotate(double m[16], int axis, double deg);

/* ---- test volumes and writers (vp_gen.c) ---- */
enum vp_gen_kind {
    VP_GEN_NONE = 0,
    VP_GEN_SPHERE,          /* constant-density ball, radius 0.4*min dim,
                               value 200 (uint8/16) or 1.0 (float), 0 outside */
    VP_GEN_MARSCHNER_LOBB,  /* Marschner & Lobb 1994 test signal, alpha 0.25,
                               f_M 6, over [-1,1]^3; 0..1 mapped to full range */
    VP_GEN_PHANTOM,         /* a head-like phantom: shells, ellipsoids */
    VP_GEN_RAMP,            /* linear ramp along z, 0 .. full range */
    VP_GEN_COUNT
};
/* Fill out (dim[0]*dim[1]*dim[2] voxels of the given type, x fastest). */
int vp_gen_volume(void *out, int type, const size_t dim[3], int kind,
                  char *err, size_t errlen);
/* Trilinear resampling of in (idim) to out (odim), same type. */
int vp_volume_resample(void *out, const size_t odim[3], const void *in,
                       const size_t idim[3], int type, char *err,
                       size_t errlen);
/* Write a NRRD file (.nrrd attached header; raw, or gzip if gzip != 0),
 * through a temporary file renamed into place. */
int vp_nrrd_write(const char *path, const void *voxels, int type,
                  const size_t dim[3], int gzip, char *err, size_t errlen);
/* The same with the index-to-world transform of geom (spacing, dir,
 * origin, space; NULL = unit spacing, no orientation): writes "space
 * directions" and "space origin" ("space: left-posterior-superior" for
 * VP_SPACE_LPS, "space dimension: 3" otherwise). */
int vp_nrrd_write_geom(const char *path, const void *voxels, int type,
                       const size_t dim[3], const vp_volfile *geom, int gzip,
                       char *err, size_t errlen);

#endif
