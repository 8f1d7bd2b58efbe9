/*
 * web.h: bin/master --serve, a viewer in the browser.
 *
 *   serve.c  the frame loop of the viewer (main thread, the only one that
 *            talks to PVM): waits for the newest state the page asked
 *            for, renders it through pvmrun_frame (the same doorbell and
 *            rebroadcast as a scene file's frames), cheaper while the user
 *            drags and again at the scene's quality when they stop;
 *            checks the page's commands, saves scenes and frames
 *   web.c    the HTTP server (libmicrohttpd, its own threads): the page's
 *            files, the state as JSON, frames as raw RGBA, commands;
 *            the per-run token, the Host check, body limits
 *
 * The two meet in one web_shared under one mutex.  The page never sends
 * a view delta: every view it posts is the whole view ('view reset',
 * three rotations, 'scale', 'translate'), so the newest state replaces
 * any the frame loop has not rendered yet (coalescing without a queue).
 */
#ifndef WEB_H
#define WEB_H

#include <pthread.h>
#include <stddef.h>
#include <stdint.h>

#include "master.h"

#define WEB_HIST_BINS 256
#define WEB_BODY_MAX (64 * 1024)    /* bytes of a request body */
#define WEB_TOKEN_LEN 32            /* hex digits */

/* What the page asked for besides a new state. */
enum {
    WEB_REQ_NONE = 0,
    WEB_REQ_SAVE_SCENE,
    WEB_REQ_SAVE_FRAME,
    WEB_REQ_COUNT
};

typedef struct web_shared {
    pthread_mutex_t mu;
    pthread_cond_t wake;        /* frame loop: new state, request, quit */
    pthread_cond_t frame_cv;    /* long polls: new frame, save done, quit */
    /* the state the page asked for (serve.c checks and applies) */
    scene *want;                /* owned: newest accepted state */
    uint64_t want_seq;          /* accepted commands so far */
    int want_interactive;       /* newest command came from a drag */
    uint64_t state_seq;         /* bumps when the settings change */
    /* requests */
    int quit;                   /* 1: the page asked to quit */
    int stopping;               /* 1: the frame loop is ending */
    int req;                    /* WEB_REQ_*, one at a time */
    uint64_t req_seq, req_done; /* request counter / last one done */
    int req_rc;                 /* result of the last one: 0 or -1 */
    char req_msg[1200];         /* file written, or the error */
    /* newest frame */
    unsigned char *rgba;        /* owned: w*h*4 bytes, opaque */
    int w, h;
    uint64_t frame_seq;         /* frames rendered so far */
    uint64_t frame_applied;     /* want_seq the frame shows */
    int frame_refined;          /* 1: at the scene's quality */
    double t_setup, t_render, t_composite, t_collect, t_total; /* ms */
    double fps;                 /* frames/s over the last second */
    char note[1300];             /* last message of the frame loop, "" */
    /* the volume's values (for the opacity editor) */
    double vmin, vmax;          /* value range of the volume */
    uint64_t hist[WEB_HIST_BINS];
} web_shared;

/* serve.c */
/* Run the viewer until 'quit' from the page (returns, slaves still
 * running) or a signal (master_die).  s holds the scene file's settings
 * after main's checks; SCENE's 'render' lines write no frames. */
void serve_run(master *m, scene *s);
/* Check a command from the page (scene lines, or 'preset NAME') against
 * the state in sh->want and apply it there; called by web.c with sh->mu
 * held.  0, or -1 with a message for the page in err (state unchanged). */
int serve_command(web_shared *sh, const char *body, int interactive,
                  char *err, size_t errlen);
/* The names of the colour presets, space separated. */
const char *serve_preset_names(void);

/* web.c */
typedef struct web_server web_server;
/* Check ADDR:PORT (loopback unless remote); 0 or -1 with err. */
int web_parse_addr(const char *spec, int remote, char *host, size_t hostlen,
                   int *port, char *err, size_t errlen);
/* Start serving on host:port; prints nothing.  NULL with err. */
web_server *web_start(web_shared *sh, const char *host, int port,
                      char *err, size_t errlen);
/* The page's address with the token, "http://127.0.0.1:PORT/?token=..." */
const char *web_url(const web_server *w);
/* Stop (waits for the request threads) and free; NULL-safe. */
void web_stop(web_server *w);

#endif
