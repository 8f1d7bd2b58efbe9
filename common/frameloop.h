/*
 * frameloop.h: the frame loop both renderers run, bin/master (the PEs
 * over PVM) and bin/vprender (one renderer context): frame commands in
 * the scene language (scene.h) from the scene file, then from standard
 * input; every 'render' line is one frame, handed to the caller's render
 * function; each frame's output is named by 'render FILE' or the '-o'
 * pattern (outfile.h), relative names under an optional base directory.
 *
 * What stays with each program is what differs between them: how a
 * frame is made (send it to PE 0 and take the image back, or render it
 * in-process), and the checks the master makes before it spawns
 * anything beyond frameloop_check_file.
 *
 * Who calls it: master/master.c, master/vprender.c.  Library code:
 * returns errors with the message in fl->err; never prints or exits (a
 * bad line typed on a terminal goes to the caller's line_error).
 */
#ifndef FRAMELOOP_H
#define FRAMELOOP_H

#include <signal.h>
#include <stddef.h>
#include <stdio.h>

#include "scene.h"

/* Results of frameloop_stream / frameloop_file / frameloop_run. */
enum {
    FRAMELOOP_ERR = -1,     /* a bad line, a render or read failure */
    FRAMELOOP_END = 0,      /* end of input */
    FRAMELOOP_QUIT = 1,     /* a 'quit' line */
    FRAMELOOP_STOP = 2      /* *stop became non-zero (a signal) */
};

typedef struct frameloop frameloop;

struct frameloop {
    /* ---- set by the caller ---- */
    /* Make the frame s describes ('render' at file:lineno).  0, or -1
     * with the message in fl->err to end the run.  The loop calls
     * scene_rendered afterwards. */
    int (*render)(frameloop *fl, scene *s, const char *file, int lineno);
    /* A bad line read from a terminal: shown, the session goes on.  NULL:
     * a bad line ends the run wherever it comes from. */
    void (*line_error)(frameloop *fl, const char *msg);
    /* Called once before standard input is read, when it is a terminal
     * (to say that commands are read from it); may be NULL. */
    void (*on_terminal)(frameloop *fl);
    /* Called before a line is read from standard input when none is
     * there yet (the read would wait for a terminal or a pipe), so the
     * caller can finish the frames it has in flight; may be NULL.  With
     * it set, standard input is read unbuffered when it is not a
     * regular file, so "none there yet" is what poll(2) says. */
    void (*idle)(frameloop *fl);
    void *arg;                          /* the caller's, borrowed */
    const volatile sig_atomic_t *stop;  /* non-zero: stop before the next
                                           line; NULL: never */
    /* output names */
    const char *pattern;    /* -o, checked by outfile_pattern_check */
    int nconv;              /* conversions in the pattern: 0 or 1 */
    int same_name;          /* --same-name: frames may share a name */
    const char *out_dir;    /* base for relative names; NULL or "": the
                               working directory */
    int pattern_frames;     /* frames a 0-conversion pattern named */
    /* ---- results ---- */
    char err[4600];         /* message of the last error */
};

/* Feed the lines of f (named fname in messages) to s, calling render for
 * every 'render' line.  Returns FRAMELOOP_END, _QUIT, _STOP or _ERR. */
int frameloop_stream(frameloop *fl, scene *s, FILE *f, const char *fname);

/* frameloop_stream on the file at path ("cannot open scene ..."). */
int frameloop_file(frameloop *fl, scene *s, const char *path);

/* How both programs read frame commands: the scene file (path; NULL:
 * none), then standard input, whose relative volume paths are taken from
 * the working directory.  Returns as frameloop_stream. */
int frameloop_run(frameloop *fl, scene *s, const char *path);

/* Check a scene file before anything is rendered or spawned: every
 * line, the volume header at the first render and whenever the volume
 * changes (scene_volume_open), and every frame's output name
 * (frameloop_output, on its own count: fl->pattern_frames is left
 * alone).  Nothing is rendered; fl's callbacks are not called.  s ends
 * in the state after the last line (pass a copy to keep the start).
 * Returns the number of renders, or -1 with fl->err. */
int frameloop_check_file(frameloop *fl, scene *s, const char *path);

/* The output name of frame index (from 0) for s: 'render FILE', else the
 * pattern expanded with index; relative names under fl->out_dir.  0, or
 * -1 when it does not fit in out (len). */
int frameloop_name(const frameloop *fl, const scene *s, int index,
                   char *out, size_t len);

/* frameloop_name, checked for writing: a pattern without a conversion
 * names at most one frame unless same_name (counted in pattern_frames),
 * and the directory of the name exists (made if missing).  where
 * prefixes the messages ("FILE:LINE: ").  0 or -1 with fl->err. */
int frameloop_output(frameloop *fl, const scene *s, int index,
                     const char *where, char *out, size_t len);

#endif
