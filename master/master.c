/*
 * master.c: bin/master, the master process of the parallel volume
 * renderer (after "Binary-Swap and Shear-Warp Volume Renderer on the
 * T3D", 1995, over PVM 3 instead of the T3D's shared memory).
 *
 *   master [options] [SCENE | -]
 *
 * Reads frame commands in the scene language (common/scene.h) from the
 * scene file and then from standard input ('-' or no SCENE: standard
 * input only).  Everything that can be checked is checked before any
 * slave is spawned: the options, every line of the scene file, and the
 * header of every volume it names.  At the first 'render' it starts the
 * virtual machine and its slaves (pvmrun.c), then sends per frame only
 * what changed to PE 0 and writes the image it gets back (frames.c).
 *
 * The options live in one table (name, type, min, max, default, help)
 * that drives parsing (common/opt.h: "--timing FILE" or
 * "--timing=FILE", as vprender), --help and the range checks.
 */
#include <errno.h>
#include <limits.h>
#include <malloc.h>
#include <signal.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "master.h"
#include "png_out.h"
#include "outfile.h"
#include "web.h"

typedef opt_def opt;

#define OFF(f) offsetof(master_opts, f)

static const opt opts[] = {
    { "-n", OPT_INT, 1, MSG_MAX_PES, "CPUs", "P", OFF(npes),
      "number of slaves (PEs) to spawn" },
    { "-o", OPT_STR, 0, 0, "frame%04d.png", "PATTERN", OFF(pattern),
      "output frame names, one %d (frame index from 0); relative names "
      "are taken from the scene file's directory when started from the "
      "pvm console, else from the working directory" },
    { "--same-name", OPT_FLAG, 0, 1, "off", NULL, OFF(same_name),
      "allow several frames under one output name (a pattern without "
      "%d): each frame replaces the one before" },
    { "--alpha", OPT_FLAG, 0, 1, "off", NULL, OFF(alpha),
      "write RGBA PNGs (default: RGB over the background)" },
    { "--png-level", OPT_INT, 0, 9, "1", "N", OFF(png_level),
      "compression of the PNG frames (Up filter): 1 our own deflate "
      "encoder, measured fastest (about half the CPU of libdeflate's "
      "level 1 on orbit frames, 0-18 % larger); 2..9 libdeflate's levels, "
      "smaller and slower (9: 15-25 % below 1, 15-40x the CPU); 0 "
      "uncompressed (8x larger; for batch runs that post-process)" },
    { "--timing", OPT_STR, 0, 0, "none", "FILE.csv", OFF(timing),
      "write one CSV row of per-phase times (max over PEs) per frame" },
    { "--stats", OPT_FLAG, 0, 1, "off", NULL, OFF(stats),
      "print renderer statistics per frame on stderr" },
    { "--no-zlib", OPT_FLAG, 0, 1, "off", NULL, OFF(no_zlib),
      "send collect pieces uncompressed (default: zlib only for PEs on "
      "another host than PE 0)" },
    { "--zlib", OPT_FLAG, 0, 1, "off", NULL, OFF(zlib_local),
      "compress collect pieces on PE 0's host too (costs more than it "
      "saves there: memory is faster than zlib)" },
    { "--no-shm", OPT_FLAG, 0, 1, "off", NULL, OFF(no_shm),
      "send big payloads (binary-swap and collect pieces, the final "
      "image) inside PVM messages also between processes on one host "
      "(default: through shared memory there, PVM carrying a small "
      "reference; across hosts always inside PVM messages)" },
    { "--no-direct", OPT_FLAG, 0, 1, "off", NULL, OFF(no_direct),
      "route messages through the pvmds (default: PvmRouteDirect up to "
      "128 PEs, through the pvmds above)" },
    { "--frag-size", OPT_INT, 4080, 1048576, "1048576", "BYTES",
      OFF(frag_size), "PvmFragSize for packed (small) messages; images "
      "are packed in place, one fragment each" },
    { "--slave", OPT_STR, 0, 0, "next to master", "PATH", OFF(slave),
      "the slave executable (absolute path)" },
    { "--timeout", OPT_INT, 1, 86400, "600", "S", OFF(timeout_s),
      "give up when a frame takes longer than S seconds" },
    { "--frames", OPT_INT, 0, 100000000, "0", "N", OFF(frames_hint),
      "expected frame count for the progress line (0: count the scene)" },
    { "--rebalance", OPT_INT, 0, 10000, "0", "PCT", OFF(rebalance),
      "when the transfer function changes, redo the k-d decomposition "
      "(the PEs re-read their bricks) if the bricks' imbalance under it "
      "exceeds 1 + PCT/100; 0 never" },
    { "--balance-time", OPT_INT, 0, 10000, "5", "PCT", OFF(balance_time),
      "with P > 1, render the first frame of a volume once to measure "
      "(classifying one axis copy), and if the PEs' render times are more "
      "than PCT % out of balance, re-split the bricks with each brick's "
      "share weighed by its measured time (the PEs re-read them) before "
      "rendering it for real; 0 never (bricks balanced on non-empty "
      "voxels only)" },
    { "--balance-margin", OPT_INT, 0, 50, "0", "PCT",
      OFF(balance_margin),
      "with P > 1, each PE also holds PCT % of the volume's extent beyond "
      "each cut of its brick, and after every frame the cuts move inside "
      "that margin toward the balance of the PEs' measured render times "
      "(no re-read; more memory per PE); 0 keeps the cuts fixed" },
    { "--join", OPT_FLAG, 0, 1, "off", NULL, OFF(join),
      "join the virtual machine running under $PVM_TMP (or /tmp) instead "
      "of starting a private one for this run (also PVR_JOIN=1; a master "
      "spawned from the pvm console joins its machine)" },
    { "--hosts", OPT_STR, 0, 0, "none", "FILE", OFF(hosts_file),
      "run the PEs on the hosts of FILE (a PVM hostfile or one host name "
      "a line; '.' is this host), round-robin in the order listed; the "
      "slave and the volume must be at the same paths there" },
    { "--host", OPT_LIST, 0, 0, "none", "NAME", OFF(host_arg),
      "run PEs on host NAME (repeatable; the hosts go in the order given, "
      "after those of --hosts; NAME may be followed by hostfile options "
      "such as 'NAME ep=DIR')" },
    { "--pvmd-name", OPT_STR, 0, 0, "", "NAME", OFF(pvmd_name),
      "host name a private pvmd runs under (default: localhost, or this "
      "host's name with --hosts/--host; it must not resolve to loopback "
      "then)" },
    { "--serve", OPT_STR, 0, 0, "none", "[ADDR:]PORT", OFF(serve),
      "instead of writing the scene's frames, serve a viewer page at "
      "http://ADDR:PORT/ (ADDR default 127.0.0.1, PORT 0 picks a free "
      "one; the URL with its per-run token is printed): the scene gives "
      "the starting state, the browser turns and zooms the volume, edits "
      "the transfer function and saves scenes and frames into the "
      "output directory (the -o pattern's)" },
    { "--serve-remote", OPT_FLAG, 0, 1, "off", NULL, OFF(serve_remote),
      "allow --serve on a non-loopback address (anyone who can reach it "
      "and has the URL's token can drive the master; prints a warning)" },
    { "--render-delay", OPT_INT, 0, 600000, "0", "MS", OFF(delay_ms),
      "testing: every PE sleeps MS before rendering each frame" },
    { "--bell-delay", OPT_INT, 0, 600000, "0", "MS", OFF(bell_delay_ms),
      "testing: print PE 0's doorbell address, then wait MS before "
      "connecting to it" },
    { "--quiet", OPT_FLAG, 0, 1, "off", NULL, OFF(quiet),
      "no progress line and no summary table" },
    { "--verbose", OPT_FLAG, 0, 1, "off", NULL, OFF(verbose),
      "print the bricks, the hosts added, the PEs' task ids, pids and "
      "hosts, and the doorbell's addresses" },
    { "--help", OPT_ACTION, 0, 0, "", NULL, 0, "this text" },
    { "--version", OPT_ACTION, 0, 0, "", NULL, 0,
      "print the version and exit" },
};
#define NOPTS (sizeof opts / sizeof opts[0])

/* SIGINT, SIGTERM, SIGHUP, SIGQUIT while waiting for frame commands:
 * fgets returns (no SA_RESTART) and the run ends through master_die,
 * which kills the slaves and halts a private pvmd.  A second signal
 * removes a frame's temporary file and kills at once; the guard
 * (guard.c) then removes the private virtual machine. */
static volatile sig_atomic_t got_signal;

static void on_signal(int sig)
{
    if (got_signal) {
        outfile_remove_temps();
        signal(sig, SIG_DFL);
        raise(sig);
        return;
    }
    got_signal = sig;
}

int master_signal(void)
{
    return (int)got_signal;
}

static void catch_signals(void)
{
    static const int sigs[] = { SIGINT, SIGTERM, SIGHUP, SIGQUIT };
    struct sigaction sa;
    size_t i;

    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    for (i = 0; i < sizeof sigs / sizeof sigs[0]; i++)
        sigaction(sigs[i], &sa, NULL);
}

void master_die(master *m, const char *fmt, ...)
{
    va_list ap;

    fflush(stdout);
    fprintf(stderr, "master: error: ");
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fputc('\n', stderr);
    if (m)
        writer_stop(m);
    if (m && m->started)
        pvmrun_abort(m);
    exit(1);
}

static void usage(FILE *f)
{
    char line[1024];
    size_t i;

    fprintf(f, "usage: master [options] [SCENE | -]\n"
            "Renders the frames of a scene with P slaves over PVM "
            "(binary-swap, shear-warp).\nFrame commands come from SCENE, "
            "then from standard input ('-': standard input only).\n"
            "options (--name VALUE or --name=VALUE):\n");
    for (i = 0; i < NOPTS; i++) {
        opt_help_line(&opts[i], line, sizeof line);
        fprintf(f, "%s\n", line);
    }
}

static void parse_options(master *m, int argc, char **argv)
{
    opt_parser p;
    const opt *o = NULL;
    const char *word = NULL, *args[OPT_ACTION_MAX];
    char err[1200];
    int rc;

    opt_begin(&p, argc, argv);
    while ((rc = opt_next(&p, opts, NOPTS, &m->o, &o, &word, args, err,
                          sizeof err)) != OPT_END) {
        if (rc < 0)
            master_die(m, "%s (see 'master --help')", err);
        if (rc == OPT_WORD) {
            if (m->scene_path)
                master_die(m, "more than one scene given ('%s' and '%s')",
                           m->scene_path, word);
            m->scene_path = word;
        } else if (rc == OPT_DO && !strcmp(o->name, "--help")) {
            usage(stdout);
            exit(0);
        } else if (rc == OPT_DO) {
            const char *name = strrchr(argv[0], '/');
            opt_version_line(name ? name + 1 : argv[0], err, sizeof err);
            printf("%s\n", err);
            exit(0);
        }
    }
}

/* The output pattern: at most one integer conversion (outfile.h); and
 * the frame loop's output names (common/frameloop.h) from the options. */
static void check_pattern(master *m)
{
    char err[1200];

    if (outfile_pattern_check(m->o.pattern, &m->fl.nconv, err,
                              sizeof err))
        master_die(m, "%s", err);
    m->fl.pattern = m->o.pattern;
    m->fl.same_name = m->o.same_name;
    m->fl.out_dir = m->out_dir;
}

/* Directory part of path into out ("" if none). */
static void dir_of(const char *path, char *out, size_t len)
{
    const char *slash = strrchr(path, '/');
    if (slash == NULL) {
        out[0] = '\0';
        return;
    }
    if (slash == path)
        snprintf(out, len, "/");
    else
        snprintf(out, len, "%.*s", (int)(slash - path), path);
}

/* Check every line of the scene file, every volume header it names and
 * every output name, before anything is spawned (on a copy of the
 * scene).  Returns the number of renders. */
static int check_scene_file(master *m, const scene *init)
{
    scene *s = malloc(sizeof *s);
    int renders;

    if (s == NULL)
        master_die(m, "out of memory");
    *s = *init;
    renders = frameloop_check_file(&m->fl, s, m->scene_path);
    if (renders < 0)
        master_die(m, "%s", m->fl.err);
    free(s);
    return renders;
}

/* Is the volume of s the one the PEs hold? */
static void volume_key(const scene *s, char *key, size_t len)
{
    scene_volume_key(&s->vol, key, len);
}

static void print_stats(const master *m, const msg_image *img,
                        const char *name)
{
    char fx[128], built[128];

    if (!m->o.stats)
        return;
    vp_effects_names(img->tmax.effects, fx, sizeof fx);
    vp_built_names(img->tmax.rebuilt, built, sizeof built);
    fprintf(stderr, "master: frame %d: %s: render %.2f composite %.2f "
            "collect %.2f ms (max over PEs); classify %.2f shade %.2f "
            "ms; classified %llu bytes, %.2f bytes/voxel, %llu "
            "non-empty voxels; effects %s; rebuilt %s\n", img->frame,
            name, img->tmax.render_ms, img->tmax.composite_ms,
            img->tmax.collect_ms, img->tmax.classify_ms,
            img->tmax.shade_ms,
            (unsigned long long)img->tmax.classified_bytes,
            img->tmax.nonempty_voxels
                ? (double)img->tmax.classified_bytes
                      / (double)img->tmax.nonempty_voxels : 0.0,
            (unsigned long long)img->tmax.nonempty_voxels, fx, built);
}

/* The frame pipeline: the frame sent last (m->pending) has its image
 * received and handed to the writer thread.  do_render calls it after
 * sending the next frame, so PE 0 finds that frame's message waiting
 * when it has sent this image, and the PEs never wait for the master's
 * round trip (receive, hand over, read the next command, send); before
 * anything that needs no frame in flight (a volume, a measuring frame);
 * and when the next command is not there yet (frameloop's idle), so a
 * frame asked for on a terminal or a pipe is written without waiting
 * for the next one. */
static void pipeline_finish(master *m)
{
    msg_image img;
    char err[512];

    if (!m->pending)
        return;
    pvmrun_recv_image(m, &img);
    /* the frame after the one in flight gets the moved cuts */
    if (setup_move_cuts(m, &img, err, sizeof err))
        master_die(m, "frame %d: %s", img.frame, err);
    print_stats(m, &img, m->pending_name);
    /* the writer writes this frame while the PEs render the next one */
    writer_submit(m, m->pending_name, &img, m->pending_scene,
                  m->pending_t0, m->pending_c0);
    m->pending = 0;
}

static void on_idle(frameloop *fl)
{
    pipeline_finish(fl->arg);
}

/* One frame of the run: the volume to the PEs if it changed (spawning
 * them at the first frame), what changed of the scene to PE 0, then the
 * image of the frame before (pipeline_finish).  Dies on failure. */
static int do_render(frameloop *fl, scene *s, const char *file, int lineno)
{
    master *m = fl->arg;
    char err[2400], key[1100], name[2100], where[1200];
    unsigned what = 0;
    msg_image img;
    double t0, c0;
    int calibrate = 0;

    snprintf(where, sizeof where, "%s:%d: ", file, lineno);
    if (frameloop_output(fl, s, m->frame, where, name, sizeof name))
        master_die(m, "%s", fl->err);
    volume_key(s, key, sizeof key);
    if (!m->started || strcmp(key, m->volkey) != 0
        || (m->o.rebalance > 0 && (s->changed & SCENE_CH_TF)))
        pipeline_finish(m);     /* a volume may follow: none in flight */
    if (m->started && strcmp(key, m->volkey) == 0 && m->o.rebalance > 0
        && (s->changed & SCENE_CH_TF)) {
        int redo;
        if (setup_rebalance(m, s, &redo, err, sizeof err))
            master_die(m, "%s:%d: 'render': %s", file, lineno, err);
        if (redo) {
            pvmrun_volume(m);
            what = MSG_FR_VIEW | MSG_FR_TF;
        }
    }
    switch (pvmrun_volume_for(m, s, err, sizeof err)) {
    case -1:
        master_die(m, "%s:%d: 'render': %s", file, lineno, err);
    case 1:                     /* new bricks: the PEs need everything */
        what = MSG_FR_VIEW | MSG_FR_TF;
        calibrate = m->o.npes > 1 && m->o.balance_time > 0;
        break;
    default:
        break;
    }
    if (m->frame == 0)
        what = MSG_FR_VIEW | MSG_FR_TF;
    if (s->changed & (SCENE_CH_VIEW | SCENE_CH_IMAGE))
        what |= MSG_FR_VIEW;
    if (s->changed & (SCENE_CH_TF | SCENE_CH_SHADE | SCENE_CH_QUALITY))
        what |= MSG_FR_TF;
    t0 = clk_mono_ms();
    c0 = clk_cpu_ms();
    if (calibrate) {
        /* measure how long each brick takes, re-split on that, then
         * render the frame for real (it builds the other axis copies
         * either way); the measuring frame keeps no number */
        int redo;
        pvmrun_frame(m, s, what | MSG_FR_CALIBRATE, &img);
        m->frame--;
        if (setup_balance_time(m, img.pe_ms, &redo, err, sizeof err))
            master_die(m, "%s:%d: 'render': %s", file, lineno, err);
        if (redo)
            pvmrun_volume(m);
        what = MSG_FR_VIEW | MSG_FR_TF;
    }
    /* the image comes back in the 8 bits the PNG holds */
    pvmrun_send_frame(m, s, what | (m->o.alpha ? MSG_FR_RGBA8
                                               : MSG_FR_RGB8));
    /* the writer readies its buffers while the first frame renders */
    writer_start(m, s->p.width, s->p.height, m->o.alpha ? 4 : 3);
    if (m->pending) {
        pipeline_finish(m);
        /* this frame's time begins when the one before is handed over,
         * so the frames' times add up to the run's wall time */
        t0 = clk_mono_ms();
        c0 = clk_cpu_ms();
    }
    if (m->pending_scene == NULL) {
        m->pending_scene = malloc(sizeof *m->pending_scene);
        if (m->pending_scene == NULL)
            master_die(m, "out of memory");
    }
    snprintf(m->pending_name, sizeof m->pending_name, "%s", name);
    *m->pending_scene = *s;
    m->pending_t0 = t0;
    m->pending_c0 = c0;
    m->pending = 1;
    return 0;
}

static void line_error(frameloop *fl, const char *msg)
{
    (void)fl;
    fprintf(stderr, "master: error: %s\n", msg);
}

static void on_terminal(frameloop *fl)
{
    master *m = fl->arg;

    if (!m->o.quiet)
        fprintf(stderr, "master: reading frame commands from the terminal "
                "(end with 'quit' or Ctrl-D)\n");
}

/* The frames of the run: the scene file, then standard input (a bad line
 * typed on a terminal is reported and the session goes on). */
static void run_frames(master *m, scene *s)
{
    m->fl.render = do_render;
    m->fl.line_error = line_error;
    m->fl.on_terminal = on_terminal;
    m->fl.idle = on_idle;
    m->fl.stop = &got_signal;
    m->fl.arg = m;
    switch (frameloop_run(&m->fl, s, m->scene_path)) {
    case FRAMELOOP_ERR:
        master_die(m, "%s", m->fl.err);
    case FRAMELOOP_STOP:
        master_die(m, "interrupted by signal %d after %d frames",
                   (int)got_signal, m->frame - m->pending);
    default:
        break;
    }
}

int main(int argc, char **argv)
{
    master *m;
    scene *s;
    long ncpu;
    int renders = 0;

    /* common/pvm-notes.md §3.2: keep big message buffers out of mmap/munmap churn */
    mallopt(M_MMAP_THRESHOLD, 256 << 20);
    mallopt(M_TRIM_THRESHOLD, 256 << 20);
    m = calloc(1, sizeof *m);
    s = malloc(sizeof *s);
    if (m == NULL || s == NULL) {
        fprintf(stderr, "master: error: out of memory\n");
        return 1;
    }
    m->bell = -1;
    m->guard_fd = -1;
    ncpu = sysconf(_SC_NPROCESSORS_ONLN);
    m->o.npes = ncpu < 1 ? 1 : ncpu > MSG_MAX_PES ? MSG_MAX_PES : (int)ncpu;
    m->o.pattern = "frame%04d.png";
    m->o.timeout_s = 600;
    m->o.frag_size = 1048576;
    m->o.png_level = 1;
    m->o.balance_time = 5;
    catch_signals();
    parse_options(m, argc, argv);
    check_pattern(m);
    png_out_level_set(m->o.png_level);
    if (geteuid() == 0 && getenv("PVM_ALLOW_ROOT") == NULL) {
        /* libpvm would print a banner and exit(1) in the first call */
        fprintf(stderr, "master: error: running as root needs "
                "PVM_ALLOW_ROOT=1 in the environment (PVM refuses root "
                "otherwise): export PVM_ALLOW_ROOT=1\n");
        return 1;
    }
    /* Above MASTER_DIRECT_MAX PEs libpvm's direct routes fail to set up
     * (each route listens with a backlog of 1; with 256 PEs connecting
     * at once 'pvm_tc_conack() connect: Connection refused' and PE 0
     * died in the collect in about half the runs), through the pvmds
     * 256 PEs work: scripts/many_pes.sh */
    if (m->o.npes > MASTER_DIRECT_MAX && !m->o.no_direct) {
        m->o.no_direct = 1;
        if (m->o.verbose)
            fprintf(stderr, "master: %d PEs: messages go through the pvmds "
                    "(direct routes only up to %d PEs)\n", m->o.npes,
                    MASTER_DIRECT_MAX);
    }
    m->join = m->o.join || getenv("PVMEPID") != NULL
        || (getenv("PVR_JOIN") && strcmp(getenv("PVR_JOIN"), "1") == 0);
    pvmrun_check(m);
    if (m->scene_path && strcmp(m->scene_path, "-") == 0)
        m->scene_path = NULL;

    scene_init(s);
    if (m->scene_path) {
        char dir[1024];
        dir_of(m->scene_path, dir, sizeof dir);
        scene_set_dir(s, dir);
        /* Spawned by a pvmd (the console's 'spawn'): the working
         * directory is $HOME, so relative outputs go next to the scene */
        if (getenv("PVMEPID") != NULL)
            snprintf(m->out_dir, sizeof m->out_dir, "%s", dir);
        renders = check_scene_file(m, s);
    }
    if (m->o.frames_hint == 0)
        m->o.frames_hint = renders;
    frames_timing_open(m);
    msg_buf_init(&m->sb);

    if (m->o.serve)
        serve_run(m, s);        /* returns after 'quit' from the page */
    else
        run_frames(m, s);
    pipeline_finish(m);
    writer_flush(m);
    writer_stop(m);
    if (m->started)
        pvmrun_quit(m);
    frames_summary(m);
    msg_buf_free(&m->sb);
    free(m->vol);
    kd_grid_free(m->grid);
    free(m->rows);
    free(m->pending_scene);
    free(s);
    free(m);
    return 0;
}
