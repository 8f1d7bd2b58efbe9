/*
 * scene.h: the scene language (one command per line, '#' comments),
 * shared by the master, the single-process renderer and the reference
 * renderer.  The parser is a state machine fed one line at a time, so the
 * same code serves a scene file and a stream of frame commands on stdin.
 *
 *   volume PATH                    .den, .nrrd, .nhdr, .nii[.gz], .hdr,
 *                                  .img[.gz], .mha, .mhd
 *   volume PATH raw NX NY NZ TYPE [ENDIAN] [SKIP]   TYPE: int8, uint8,
 *                                  int16, ..., float64 or any NRRD type
 *                                  name; ENDIAN le|be
 *   spacing SX SY SZ | spacing file   override the volume's spacing
 *   image W H
 *   background R G B
 *   opacity scalar V0 A0 V1 A1 ...
 *   opacity gradient G0 A0 G1 A1 ... | opacity gradient off
 *   color V0 R0 G0 B0 V1 R1 G1 B1 ... | color off
 *   min-opacity A
 *   max-ray-opacity A
 *   shading off | phong AMBIENT DIFFUSE SPECULAR SHININESS [two-sided]
 *   light DX DY DZ [R G B] | light clear
 *   depthcue off | FRONT DENSITY
 *   quality SLICES_PER_VOXEL IMAGE_SCALE
 *   mode classified | octree | brute | post
 *   view reset
 *   rotate x|y|z DEGREES
 *   scale S
 *   translate TX TY
 *   render [FILE.png]
 *   quit
 *
 * Relative volume paths are taken relative to the directory of the scene
 * file they appear in (so a scene works whatever the working directory;
 * for standard input, the working directory).
 *
 * Every number that sets a renderer parameter is range-checked against
 * the renderer's settings table (vp.h, vp_settings.c), and the whole
 * state through vp_params_check after each line.
 *
 * Library code: never prints or exits; errors go to s->err as
 * "FILE:LINE: 'COMMAND': what was wrong (expected ...)".
 */
#ifndef SCENE_H
#define SCENE_H

#include <stddef.h>
#include <stdio.h>
#include <stdint.h>
#include "vp.h"

typedef struct scene_volume {
    char path[1024];        /* as resolved (absolute when the scene was) */
    int raw;                /* 1: raw layout below applies */
    size_t dim[3];
    int type;               /* enum vp_ftype: the stored type */
    int big_endian;
    uint64_t skip;
    int have_spacing;       /* 1: 'spacing' overrides the file's */
    double spacing[3];      /* > 0, finite; world units per voxel step */
} scene_volume;

/* What changed since the previous render (bits of scene.changed). */
enum {
    SCENE_CH_VOLUME = 1u << 0,
    SCENE_CH_VIEW = 1u << 1,    /* rotate/scale/translate/view reset */
    SCENE_CH_TF = 1u << 2,      /* opacity/color/min-opacity/max-ray */
    SCENE_CH_SHADE = 1u << 3,   /* shading/light/depthcue */
    SCENE_CH_IMAGE = 1u << 4,   /* image size/background */
    SCENE_CH_QUALITY = 1u << 5  /* quality/mode */
};

/* Result of feeding one line. */
enum {
    SCENE_NONE = 0,     /* a setting (or blank/comment) */
    SCENE_RENDER = 1,   /* a 'render' line: s->p is the frame's state */
    SCENE_QUIT = 2
};

typedef struct scene {
    vp_params p;                /* current settings */
    scene_volume vol;           /* current volume */
    int have_volume;
    unsigned changed;           /* SCENE_CH_* since the last render */
    char render_file[1024];     /* 'render FILE' argument, "" if none */
    int frames;                 /* renders seen so far */
    int lights_user;            /* 1 once a 'light' line replaced the default */
    char dir[1024];             /* base for relative paths, "" = cwd */
    char err[768];              /* message of the last error */
} scene;

/* Read one line (with its newline) of at most len - 2 characters from
 * f into line.  Returns 1, 0 at the end of f, or -1 with s->err naming
 * FILE:LINENO for a line too long or one holding a NUL byte; the whole
 * line is consumed either way, so a caller may report it and go on. */
int scene_read_line(scene *s, FILE *f, const char *file, int lineno,
                    char *line, size_t len);

/* Defaults as vp_params_default(); changed = everything. */
void scene_init(scene *s);

/* Set the directory relative volume paths are resolved against (the
 * scene file's directory); NULL or "" means the working directory. */
void scene_set_dir(scene *s, const char *dir);

/* Parse one line (without or with its newline).  file and line are used
 * for messages.  Returns SCENE_NONE, SCENE_RENDER, SCENE_QUIT, or -1 with
 * s->err set; on error the state is unchanged.  After SCENE_RENDER the
 * caller reads s->p / s->vol / s->changed, then calls scene_rendered(). */
int scene_feed(scene *s, const char *file, int line, const char *text);

/* Clear s->changed and s->render_file after a frame was handled. */
void scene_rendered(scene *s);

/* Open the volume v describes (raw layout or header) into vf and apply
 * the scene's 'spacing' override (the axis directions and origin stay
 * the file's).  Returns 0, or VP_ERR_* with the reader's message. */
int scene_volume_open(const scene_volume *v, vp_volfile *vf, char *err,
                      size_t errlen);

/* A text that differs whenever v names another volume or layout or
 * spacing (to tell whether a loaded volume is still the scene's). */
void scene_volume_key(const scene_volume *v, char *key, size_t len);

/* Write the whole state as scene lines that reproduce it exactly
 * (floats with 9 digits, doubles with 17; the view as 'view reset' and
 * three rotations, zoom and shift), without 'render': what the viewer's
 * "save scene" writes.  volpath replaces the volume's path when not
 * NULL.  0, or -1 when buf is too small. */
int scene_write(const scene *s, const char *volpath, char *buf, size_t len);

#endif
