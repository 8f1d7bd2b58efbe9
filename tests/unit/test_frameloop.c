/*
 * test_frameloop.c: the frame loop bin/master and bin/vprender share
 * (common/frameloop.c): which lines become frames, with which state, how
 * it ends (end of input, 'quit', a stop flag, a bad line, a render
 * error), and the output names (pattern, 'render FILE', base directory,
 * the one-frame rule of a pattern without %d).  Expected values are
 * written out by hand from the scene text.
 */
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "frameloop.h"
#include "outfile.h"
#include "scene.h"
#include "tap.h"

typedef struct seen {
    int n;                  /* renders */
    int line[8];            /* their line numbers */
    int width[8];           /* the image width each saw */
    char name[8][256];      /* their output names */
    int fail_at;            /* render number that fails, 0: none */
    volatile sig_atomic_t stop;
    int stop_at;            /* set stop after this many renders */
} seen;

static int on_render(frameloop *fl, scene *s, const char *file, int lineno)
{
    seen *v = fl->arg;
    char where[300];

    snprintf(where, sizeof where, "%s:%d: ", file, lineno);
    if (v->n < 8) {
        v->line[v->n] = lineno;
        v->width[v->n] = s->p.width;
        if (frameloop_output(fl, s, v->n, where, v->name[v->n],
                             sizeof v->name[v->n]))
            return -1;
    }
    v->n++;
    if (v->fail_at == v->n) {
        snprintf(fl->err, sizeof fl->err, "%s'render': test failure",
                 where);
        return -1;
    }
    if (v->stop_at == v->n)
        v->stop = 1;
    return 0;
}

static char volume_line[128];      /* "volume /tmp/.../v.raw raw ..." */

/* Run text (after the volume line) through a fresh loop and scene;
 * returns the loop's result. */
static int run(const char *text, frameloop *fl, seen *v,
               const char *pattern)
{
    FILE *f = tmpfile();
    scene *s = malloc(sizeof *s);
    int rc;

    if (f == NULL || s == NULL)
        return -99;
    fputs(volume_line, f);
    fputs(text, f);
    rewind(f);
    scene_init(s);
    memset(fl, 0, sizeof *fl);
    fl->render = on_render;
    fl->arg = v;
    fl->stop = &v->stop;
    fl->pattern = pattern;
    outfile_pattern_check(pattern, &fl->nconv, fl->err, sizeof fl->err);
    rc = frameloop_stream(fl, s, f, "t.scene");
    fclose(f);
    free(s);
    return rc;
}

int main(void)
{
    const char *dir = tap_tmpdir("test_frameloop");
    char path[64];
    frameloop fl;
    seen v;
    FILE *f;
    int rc;

    if (!dir)
        return tap_done();
    snprintf(path, sizeof path, "%s/v.raw", dir);
    f = fopen(path, "wb");
    if (f == NULL || fwrite("\0\1\2\3\4\5\6\7", 1, 8, f) != 8
        || fclose(f) != 0) {
        tap_ok(0, "cannot write %s", path);
        return tap_done();
    }
    snprintf(volume_line, sizeof volume_line, "volume %s raw 2 2 2 uint8\n",
             path);

    memset(&v, 0, sizeof v);
    rc = run("image 40 30\nrender\n# comment\nimage 50 30\nrender a.png\n"
             "\nrender\n", &fl, &v, "f%03d.png");
    tap_ok(rc == FRAMELOOP_END && v.n == 3 && v.line[0] == 3
           && v.line[1] == 6 && v.line[2] == 8,
           "three renders at lines 3, 6, 8, then the end (rc %d, %d "
           "renders)", rc, v.n);
    tap_ok(v.width[0] == 40 && v.width[1] == 50 && v.width[2] == 50,
           "each frame sees the state of its line (widths %d %d %d)",
           v.width[0], v.width[1], v.width[2]);
    tap_ok(strcmp(v.name[0], "f000.png") == 0
           && strcmp(v.name[1], "a.png") == 0
           && strcmp(v.name[2], "f002.png") == 0,
           "names: pattern by frame index, 'render FILE' as given (%s %s "
           "%s)", v.name[0], v.name[1], v.name[2]);

    memset(&v, 0, sizeof v);
    rc = run("render\nquit\nrender\n", &fl, &v, "f%d.png");
    tap_ok(rc == FRAMELOOP_QUIT && v.n == 1, "'quit' ends the loop "
           "before the next render (rc %d, %d renders)", rc, v.n);

    memset(&v, 0, sizeof v);
    rc = run("render\nimage 0 5\nrender\n", &fl, &v, "f%d.png");
    tap_ok(rc == FRAMELOOP_ERR && v.n == 1
           && strncmp(fl.err, "t.scene:3: 'image'", 18) == 0,
           "a bad line ends a file with the parser's message: %s", fl.err);

    memset(&v, 0, sizeof v);
    v.fail_at = 2;
    rc = run("render\nrender\nrender\n", &fl, &v, "f%d.png");
    tap_ok(rc == FRAMELOOP_ERR && v.n == 2
           && strcmp(fl.err, "t.scene:3: 'render': test failure") == 0,
           "a render error ends the loop with its message: %s", fl.err);

    memset(&v, 0, sizeof v);
    v.stop_at = 1;
    rc = run("render\nrender\n", &fl, &v, "f%d.png");
    tap_ok(rc == FRAMELOOP_STOP && v.n == 1, "the stop flag (a signal) "
           "ends the loop before the next line (rc %d)", rc);

    memset(&v, 0, sizeof v);
    rc = run("render\nrender\n", &fl, &v, "same.png");
    tap_ok(rc == FRAMELOOP_ERR && v.n == 1
           && strstr(fl.err, "t.scene:3: 'render': a second frame for "
                     "output 'same.png'") == fl.err,
           "a pattern without %%d names one frame: %s", fl.err);

    memset(&v, 0, sizeof v);
    rc = run("render x.png\nrender y.png\nrender\n", &fl, &v, "same.png");
    tap_ok(rc == FRAMELOOP_END && v.n == 3
           && strcmp(v.name[2], "same.png") == 0,
           "'render FILE' frames do not count against it (rc %d)", rc);

    {   /* the check before anything renders: counts, headers, names */
        char text[512], spath[128];
        scene *s = malloc(sizeof *s);
        FILE *sf;

        snprintf(spath, sizeof spath, "%s/t.scene", dir);
        snprintf(text, sizeof text, "%srender\nrender\nvolume %s/none.nrrd"
                 "\nimage 9 9\nrender\n", volume_line, dir);
        sf = fopen(spath, "w");
        fputs(text, sf);
        fclose(sf);
        memset(&fl, 0, sizeof fl);
        fl.pattern = "c%d.png";
        fl.nconv = 1;
        scene_init(s);
        rc = frameloop_check_file(&fl, s, spath);
        tap_ok(rc == -1 && strstr(fl.err, "t.scene:6: 'render': ")
               && strstr(fl.err, "none.nrrd"),
               "check: a missing volume is found at its render line "
               "before any frame: %s", fl.err);
        sf = fopen(spath, "w");
        fprintf(sf, "%srender\nimage 9 7\nrender x.png\nquit\nrender\n",
                volume_line);
        fclose(sf);
        scene_init(s);
        fl.pattern = "same.png";
        fl.nconv = 0;
        rc = frameloop_check_file(&fl, s, spath);
        tap_ok(rc == 2 && s->p.width == 9 && s->p.height == 7
               && fl.pattern_frames == 0,
               "check: 2 renders before 'quit', the scene in its last "
               "state, the caller's frame count untouched (rc %d)", rc);
        unlink(spath);
        free(s);
    }
    {
        scene *s = malloc(sizeof *s);
        char out[64];
        scene_init(s);
        memset(&fl, 0, sizeof fl);
        fl.pattern = "f%02d.png";
        fl.nconv = 1;
        fl.out_dir = "/scenes/dir";
        rc = frameloop_name(&fl, s, 7, out, sizeof out);
        tap_ok(rc == 0 && strcmp(out, "/scenes/dir/f07.png") == 0,
               "relative names go under the base directory: %s", out);
        snprintf(s->render_file, sizeof s->render_file, "/abs/x.png");
        rc = frameloop_name(&fl, s, 7, out, sizeof out);
        tap_ok(rc == 0 && strcmp(out, "/abs/x.png") == 0,
               "absolute names stay: %s", out);
        rc = frameloop_name(&fl, s, 7, out, 5);
        tap_ok(rc == -1, "a name that does not fit is refused");
        free(s);
    }
    return tap_done();
}
