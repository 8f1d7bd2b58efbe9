/*
 * master.h: internals of bin/master, the master process of the parallel
 * renderer (the T3D paper's host program, over PVM 3).
 *
 *   master.c   options table, scene validation, what a frame is (the
 *              loop itself: common/frameloop.c, shared with vprender)
 *   setup.c    volume header checks and the k-d decomposition
 *   pvmrun.c   the virtual machine: pvmd, spawn, INIT, doorbell, volume,
 *              frames, quit, and what happens when a PE dies
 *   frames.c   output names, PNG frames, timing CSV, summary, progress
 *   writer.c   the frame pipeline: a thread writes frame N while the
 *              PEs render frame N+1
 *   hosts.c    --hosts FILE / --host NAME: the hosts the PEs run on,
 *              checked before anything starts (names resolve, the
 *              master's pvmd name is not loopback)
 *   serve.c    --serve: the viewer's frame loop (web.h)
 *   web.c      --serve: the HTTP server for the browser page (web.h)
 */
#ifndef MASTER_H
#define MASTER_H

#include <netinet/in.h>
#include <stdio.h>
#include <stdint.h>

#include "clock.h"
#include "comm.h"
#include "frameloop.h"
#include "kd.h"
#include "msg.h"
#include "opt.h"
#include "png_out.h"
#include "scene.h"
#include "vp.h"

#define MASTER_MAX_HOSTS OPT_LIST_MAX
#define MASTER_DIRECT_MAX 128   /* PEs with direct routes (master.c) */
#define MASTER_INFLIGHT 2       /* frames sent, image not yet received */

/* A repeatable string option (--host). */
typedef opt_strlist master_strlist;

/* Option values (filled from the options table). */
typedef struct master_opts {
    int npes;               /* -n */
    const char *pattern;    /* -o, printf pattern with one %d */
    int same_name;          /* --same-name: frames may share a name */
    int alpha;              /* --alpha */
    int png_level;          /* --png-level 0..9 (png_out_level_set) */
    const char *timing;     /* --timing FILE.csv */
    int stats;              /* --stats */
    int no_zlib;            /* --no-zlib */
    int zlib_local;         /* --zlib */
    int no_direct;          /* --no-direct */
    int no_shm;             /* --no-shm */
    int frag_size;          /* --frag-size, PvmFragSize bytes */
    const char *slave;      /* --slave PATH (default: next to master) */
    int timeout_s;          /* --timeout */
    int delay_ms;           /* --render-delay (tests) */
    int bell_delay_ms;      /* --bell-delay (tests) */
    int quiet;              /* --quiet */
    int verbose;            /* --verbose */
    int frames_hint;        /* --frames N for the progress line */
    int rebalance;          /* --rebalance PCT, 0 = never */
    int balance_time;       /* --balance-time PCT, 0 = never */
    int balance_margin;     /* --balance-margin PCT, 0 = cuts fixed */
    const char *hosts_file; /* --hosts FILE */
    master_strlist host_arg;/* --host NAME, repeated */
    const char *pvmd_name;  /* --pvmd-name NAME */
    const char *serve;      /* --serve [ADDR:]PORT, NULL: no viewer */
    int serve_remote;       /* --serve-remote: allow a non-loopback ADDR */
    int join;               /* --join: the running VM, not a private one */
} master_opts;

/* One host the PEs run on (hosts.c), in the order listed. */
typedef struct master_host {
    char name[256];         /* as listed; "." is the master's host */
    char spec[1200];        /* "name options", for pvm_addhosts */
    char where[300];        /* "file:line" or "--host 'x'" for errors */
    char vmname[256];       /* the name the virtual machine knows */
    struct in_addr addr;    /* resolved here (not for ".") */
    int local;              /* "." */
    int has_ep;             /* ep= given: spawn the slave by bare name */
    int added;              /* added to the VM by this master */
} master_host;

/* One timing row (times: max over PEs, ms). */
typedef struct master_row {
    int frame;
    double setup, render, composite, collect, write, total;
    uint64_t composite_bytes, collect_bytes;
} master_row;

typedef struct master_writer master_writer;

typedef struct master {
    master_opts o;
    const char *scene_path;     /* NULL for stdin only */
    frameloop fl;               /* the frame loop and output names */
    char out_dir[1024];         /* base for relative output names, "" */
    /* VM */
    int started;                /* slaves running */
    int started_pvmd;
    int join;                   /* joins a running VM (--join, PVR_JOIN,
                                 * spawned from the console) */
    char vm_dir[1100];          /* PVM_TMP of the private VM, "" */
    int guard_fd;               /* pipe to the guard, -1 */
    int guard_pid;              /* guard process, 0 */
    int pvmd_pid;               /* the private pvmd, 0 */
    int pids[MSG_MAX_PES];      /* local PEs' pids, 0 if remote/unknown */
    int mytid;
    int tids[MSG_MAX_PES];
    int alive[MSG_MAX_PES];
    comm *c;                    /* owned */
    int bell;                   /* doorbell socket to PE 0, -1 */
    master_host hosts[MASTER_MAX_HOSTS];   /* --hosts/--host */
    int nhosts;                 /* 0: PVM places the PEs */
    char pe_host[MSG_MAX_PES][256];        /* where each PE runs */
    int nvmhosts;               /* distinct hosts the PEs run on */
    /* volume */
    msg_volume *vol;            /* owned */
    char volkey[1100];          /* the volume last sent */
    uint64_t counts[MSG_MAX_PES];
    double imbalance;           /* of the decomposition when made */
    kd_grid *grid;              /* owned: the non-empty counts it split */
    size_t own_lo[MSG_MAX_PES][3];  /* the box PE i composites, inside
                                       the brick it holds (m->vol->lo,
                                       hi: own plus the margin) */
    size_t own_hi[MSG_MAX_PES][3];
    int own_send;               /* the next frame carries the boxes */
    /* the cuts learnt for each view key (kd_view_key: principal axis
     * and side), so that an orbit's axis switch takes the cuts that
     * balanced that axis before, not the other axis's (setup.c) */
    double xf[12];              /* the volume's index-to-world map */
    int key_set[KD_VIEW_KEYS];  /* 1: key_lo, hi hold cuts for it */
    size_t key_lo[KD_VIEW_KEYS][MSG_MAX_PES][3];
    size_t key_hi[KD_VIEW_KEYS][MSG_MAX_PES][3];
    size_t split_lo[MSG_MAX_PES][3];    /* the k-d split as made: the */
    size_t split_hi[MSG_MAX_PES][3];    /* cuts of a key not yet seen */
    /* frames */
    int frame;                  /* frames sent so far */
    struct {
        int frame, width, height;
        int key;                        /* its view key, -1 unknown */
        size_t own_lo[MSG_MAX_PES][3];  /* the boxes it was sent with */
        size_t own_hi[MSG_MAX_PES][3];
    } sent_frame[MASTER_INFLIGHT];  /* sent, image not received, oldest
                                     * first (pvmrun.c) */
    int nsent;
    size_t recv_lo[MSG_MAX_PES][3]; /* the boxes of the image received
                                       last: what its times measured */
    size_t recv_hi[MSG_MAX_PES][3];
    int recv_key;               /* and its view key, -1 unknown */
    /* the frame pipeline (master.c): the frame sent last, whose image
     * comes back while the PEs render the next one */
    int pending;                /* 1: pending_* hold a frame in flight */
    char pending_name[2100];    /* its output name */
    scene *pending_scene;       /* owned: the scene it was rendered with */
    double pending_t0;          /* when its time per frame began, ms */
    double pending_c0;          /* the main thread's CPU time then, ms */
    vp_params sent;             /* parameters the PEs hold */
    msg_buf sb;                 /* send buffer */
    FILE *timing;               /* owned */
    master_row *rows;           /* owned, for the summary */
    int nrows, rows_cap;
    double t_start;             /* first frame sent, ms */
    master_writer *writer;      /* owned, NULL until the first frame */
} master;

/* master.c */
void master_die(master *m, const char *fmt, ...)
    __attribute__((format(printf, 2, 3), noreturn));
/* The signal (SIGINT/SIGTERM) that asked the run to end, 0 if none. */
int master_signal(void);

/* setup.c: fill vf for the scene's current volume (header checks);
 * 0 or -1 with err. */
int setup_volfile(const scene *s, vp_volfile *vf, char *err, size_t errlen);
/* The k-d decomposition for npes on this volume with the scene's
 * transfer function (reads the file slab by slab); fills m->vol,
 * m->counts, m->imbalance.  0 or -1 with err. */
int setup_bricks(master *m, const scene *s, const vp_volfile *vf,
                 char *err, size_t errlen);

/* With --rebalance: count the non-empty voxels of the current bricks
 * under the scene's (new) transfer function and re-split if the
 * imbalance exceeds the threshold (*redo = 1: send the volume again).
 * 0 or -1 with err. */
int setup_rebalance(master *m, const scene *s, int *redo, char *err,
                    size_t errlen);

/* With --balance-time: the PEs' measured render times pe_ms[0..P) of
 * the current bricks are pe_ms (one frame); if their max/mean exceeds
 * 1 + PCT/100, re-split with each brick's cells weighed by its measured
 * time per count (kd_grid_weigh) and set *redo = 1 (send the volume
 * again) when that predicts a real improvement.  0 or -1 with err. */
int setup_balance_time(master *m, const double *pe_ms, int *redo,
                       char *err, size_t errlen);

/* The bricks just split are m->vol->lo, hi: make them the boxes the PEs
 * composite (m->own_lo, hi) and, with --balance-margin, widen what each
 * PE holds by the margin at every inner face, so that the cuts can move
 * later without re-reading. */
void setup_hold(master *m);

/* With --balance-margin at P > 1: after a frame, move the k-d cuts
 * learnt for that frame's view key (the cuts it was rendered with at a
 * key's first frame) inside the held bricks toward the balance of the
 * PEs' measured times (img->pe_ms, with PE 0's serial work
 * img->serial_ms as its fixed time; kd_move_cuts, half a step a frame,
 * an eighth after an outlier); the next frame sent with that key
 * carries them (setup_view_cuts).  0 or -1 with err. */
int setup_move_cuts(master *m, const msg_image *img, char *err,
                    size_t errlen);

/* Before a frame with view p is sent: its view key (kd_view_key), and
 * with --balance-margin at P > 1 the cuts learnt for that key (the
 * split as made for a key not seen yet) as the boxes the PEs composite,
 * sent with the frame when they change.  Returns the key, -1 if the
 * view gives none. */
int setup_view_cuts(master *m, const vp_params *p);

/* hosts.c */
/* Read --hosts FILE and --host NAME into m->hosts and check every entry
 * (syntax, options, the name resolves here); 0 or -1 with err. */
int hosts_load(master *m, char *err, size_t errlen);
/* The name a private pvmd will run under (--pvmd-name, else this host's
 * name with hosts, else "localhost") into name; with hosts it must
 * resolve to a non-loopback address.  0 or -1 with err. */
int hosts_check_pvmd_name(const master *m, char *name, size_t len,
                          char *err, size_t errlen);
/* First IPv4 address of name; 0 or a getaddrinfo error code. */
int hosts_resolve(const char *name, struct in_addr *addr);
int hosts_is_loopback(struct in_addr a);
/* How to fix PvmIPLoopback for the master's host name. */
void hosts_loopback_hint(const char *name, char *out, size_t len);

/* guard.c: the private virtual machine of a run and the process that
 * removes it however the master ends */
/* Make the private PVM_TMP (setenv) and fork the guard; 0 or -1. */
int guard_start(master *m, char *err, size_t errlen);
void guard_pvmd_started(master *m);            /* tell it the pvmd pid */
void guard_tell(master *m, const char *what, int pid);
void guard_finish(master *m);                  /* after an orderly halt */
/* --join: a pvmd runs under PVM_TMP (else names the stale file or the
 * missing one); 0 or -1 with err. */
int guard_check_join(char *err, size_t errlen);

/* pvmrun.c */
void pvmrun_check(master *m);                  /* slave executable */
void pvmrun_start(master *m);                  /* dies on failure */
void pvmrun_volume(master *m);                 /* send m->vol */
/* Make the PEs hold the volume of s: unless they hold it already, check
 * its header, split it into bricks, start the virtual machine and the
 * PEs at the first call, and send it.  Returns 1 when it was sent, 0
 * when the PEs hold it already, -1 with err (dies on PVM failures). */
int pvmrun_volume_for(master *m, const scene *s, char *err, size_t errlen);
/* Send one frame to PE 0 (what: MSG_FR_*), without waiting for its
 * image; remembers its number and size for pvmrun_recv_image.  At most
 * MASTER_INFLIGHT frames may be sent and not yet received. */
void pvmrun_send_frame(master *m, const scene *s, unsigned what);
/* Receive the image of the oldest frame sent and not yet received, and
 * check it is that frame at that size (dies otherwise).  img->rgba
 * points into the communicator's receive buffer (writer_submit takes
 * it over). */
void pvmrun_recv_image(master *m, msg_image *img);
/* pvmrun_send_frame and pvmrun_recv_image of the same frame, with no
 * other frame in flight. */
void pvmrun_frame(master *m, const scene *s, unsigned what,
                  msg_image *img);
void pvmrun_quit(master *m);                   /* orderly end */
void pvmrun_abort(master *m);                  /* kill slaves, halt */

/* frames.c */
/* Write the frame as PNG (temp file + rename) through po (the writer's
 * state kept across frames, or NULL); 0 or -1 with err. */
int frames_write(master *m, png_out *po, const char *name,
                 const msg_image *img, const scene *s, char *err,
                 size_t errlen);
void frames_timing_open(master *m);            /* dies on failure */
/* The master's own cost of one frame (writer.c), for its timing row. */
typedef struct master_cost {
    double write_ms, write_cpu_ms;  /* the writer thread: wall, CPU */
    double total_ms;                /* main thread's wall time for it */
    double main_cpu_ms;             /* main thread's CPU time for it */
} master_cost;
void frames_record(master *m, const msg_image *img, const master_cost *c);
void frames_progress(const master *m);
void frames_summary(master *m);

/* writer.c */
/* Hand frame img (received into m->c's buffer, which the writer takes
 * over) to the writer thread, to be written to name with the look of s;
 * waits for the previous frame's write first and records its row.  t0,
 * c0: when the main thread began this frame (clk_mono_ms) and its CPU
 * time then (clk_cpu_ms).  Dies on failure. */
void writer_submit(master *m, const char *name, msg_image *img,
                   const scene *s, double t0, double c0);
/* Wait for the frame being written and record its row; dies if its
 * write failed.  Returns 0. */
int writer_flush(master *m);
/* Start the writer thread, if not yet, with the receive buffer and the
 * PNG encoder's buffers for width x height frames of channels channels
 * made ready in it (while the first frame renders).  Dies on failure. */
void writer_start(master *m, int width, int height, int channels);
/* Let a write in progress finish, then end the thread (NULL-safe;
 * records nothing, never dies: master_die calls it). */
void writer_stop(master *m);

#endif
