/*
 * frameloop.c: the frame loop of bin/master and bin/vprender (see
 * frameloop.h): scene lines in, one render call per 'render' line, and
 * the frames' output names.
 */
#include <errno.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "frameloop.h"
#include "outfile.h"

static int stopped(const frameloop *fl)
{
    return fl->stop != NULL && *fl->stop != 0;
}

/* Standard input that may make a read wait (not a regular file), read
 * unbuffered so that poll(2) sees every byte not yet read: 1.  Else 0. */
static int may_wait(const frameloop *fl, FILE *f)
{
    struct stat st;

    if (fl->idle == NULL || f != stdin)
        return 0;
    if (fstat(fileno(f), &st) == 0 && S_ISREG(st.st_mode))
        return 0;
    setvbuf(f, NULL, _IONBF, 0);
    return 1;
}

/* Is input waiting on f (or its end)? */
static int input_ready(FILE *f)
{
    struct pollfd p;

    p.fd = fileno(f);
    p.events = POLLIN;
    p.revents = 0;
    return poll(&p, 1, 0) != 0;
}

int frameloop_stream(frameloop *fl, scene *s, FILE *f, const char *fname)
{
    char line[8192];
    int lineno = 0, rc;
    /* a bad line ends the run, except on a terminal: reported, go on */
    int tty = f == stdin && isatty(0) && fl->line_error != NULL;
    int wait = may_wait(fl, f);

    while (!stopped(fl)) {
        if (wait && !input_ready(f))
            fl->idle(fl);
        rc = scene_read_line(s, f, fname, lineno + 1, line, sizeof line);
        if (rc == 0)
            break;
        lineno++;
        if (rc > 0)
            rc = scene_feed(s, fname, lineno, line);
        if (rc < 0 && tty) {
            fl->line_error(fl, s->err);
            continue;
        }
        if (rc < 0) {
            snprintf(fl->err, sizeof fl->err, "%s", s->err);
            return FRAMELOOP_ERR;
        }
        if (rc == SCENE_QUIT)
            return FRAMELOOP_QUIT;
        if (rc == SCENE_RENDER) {
            if (fl->render(fl, s, fname, lineno) != 0)
                return FRAMELOOP_ERR;
            scene_rendered(s);
        }
    }
    if (stopped(fl))
        return FRAMELOOP_STOP;
    if (ferror(f)) {
        snprintf(fl->err, sizeof fl->err, "cannot read scene '%s': %s",
                 fname, strerror(errno));
        return FRAMELOOP_ERR;
    }
    return FRAMELOOP_END;
}

int frameloop_file(frameloop *fl, scene *s, const char *path)
{
    FILE *f = fopen(path, "r");
    int rc;

    if (f == NULL) {
        snprintf(fl->err, sizeof fl->err, "cannot open scene '%s': %s",
                 path, strerror(errno));
        return FRAMELOOP_ERR;
    }
    rc = frameloop_stream(fl, s, f, path);
    fclose(f);
    return rc;
}

int frameloop_run(frameloop *fl, scene *s, const char *path)
{
    int rc;

    if (path != NULL) {
        rc = frameloop_file(fl, s, path);
        if (rc != FRAMELOOP_END)
            return rc;
        /* frame commands continue on standard input */
        scene_set_dir(s, NULL);
    }
    if (isatty(0) && fl->on_terminal != NULL)
        fl->on_terminal(fl);
    return frameloop_stream(fl, s, stdin, "-");
}

/* frameloop_check_file's frame: the header and the name, no render. */
typedef struct check_state {
    int renders;
} check_state;

static int check_render(frameloop *fl, scene *s, const char *file,
                        int lineno)
{
    check_state *c = fl->arg;
    char err[2400], where[1200], name[2100];

    if (c->renders == 0 || (s->changed & SCENE_CH_VOLUME)) {
        vp_volfile vf;
        if (scene_volume_open(&s->vol, &vf, err, sizeof err) < 0) {
            snprintf(fl->err, sizeof fl->err, "%s:%d: 'render': %s", file,
                     lineno, err);
            return -1;
        }
    }
    snprintf(where, sizeof where, "%s:%d: ", file, lineno);
    if (frameloop_output(fl, s, c->renders, where, name, sizeof name))
        return -1;
    c->renders++;
    return 0;
}

int frameloop_check_file(frameloop *fl, scene *s, const char *path)
{
    frameloop *chk = malloc(sizeof *chk);
    check_state c = { 0 };
    int rc;

    if (chk == NULL) {
        snprintf(fl->err, sizeof fl->err, "out of memory");
        return -1;
    }
    *chk = *fl;                 /* the output settings and their count */
    chk->render = check_render;
    chk->line_error = NULL;
    chk->on_terminal = NULL;
    chk->stop = NULL;
    chk->arg = &c;
    rc = frameloop_file(chk, s, path);
    if (rc == FRAMELOOP_ERR)
        snprintf(fl->err, sizeof fl->err, "%s", chk->err);
    free(chk);
    return rc == FRAMELOOP_ERR ? -1 : c.renders;
}

int frameloop_name(const frameloop *fl, const scene *s, int index,
                   char *out, size_t len)
{
    char name[1100];
    int n;

    if (s->render_file[0])
        snprintf(name, sizeof name, "%s", s->render_file);
    else if (outfile_pattern_format(name, sizeof name, fl->pattern, index))
        return -1;
    if (name[0] != '/' && fl->out_dir != NULL && fl->out_dir[0])
        n = snprintf(out, len, "%s/%s", fl->out_dir, name);
    else
        n = snprintf(out, len, "%s", name);
    return n < 0 || (size_t)n >= len ? -1 : 0;
}

int frameloop_output(frameloop *fl, const scene *s, int index,
                     const char *where, char *out, size_t len)
{
    char err[4400];

    if (!s->render_file[0] && fl->nconv == 0 && !fl->same_name
        && fl->pattern_frames++ > 0) {
        snprintf(fl->err, sizeof fl->err, "%s'render': a second frame for "
                 "output '%s' (the '-o' pattern has no %%d; give one, name "
                 "each frame with 'render FILE', or allow it with "
                 "--same-name)", where, fl->pattern);
        return -1;
    }
    if (frameloop_name(fl, s, index, out, len)) {
        snprintf(fl->err, sizeof fl->err, "%s'render': output name from "
                 "'%s' is too long", where,
                 s->render_file[0] ? s->render_file : fl->pattern);
        return -1;
    }
    if (outfile_dir_prepare(out, err, sizeof err)) {
        snprintf(fl->err, sizeof fl->err, "%s%s", where, err);
        return -1;
    }
    return 0;
}
