/*
 * writer.c: the master's frame pipeline.  A writer thread encodes and
 * writes frame N (frames_write: PNG through a temporary file and a
 * rename) while the main thread sends frame N+1 and the PEs render it,
 * so the write leaves the critical path whenever it is shorter than a
 * frame.  One frame is written at a time and frames are handed over in
 * the order they were rendered, so they come out complete and in order.
 *
 * The image bytes are not copied: the main thread swaps the receive
 * buffer that holds frame N (comm_pvm.c) with the writer's previous one,
 * so the next receive goes to the other buffer (an image that came
 * through shared memory is copied once into it, freeing the slot).  libpvm is not
 * thread-safe; the writer thread never calls it.
 *
 * Timing: a frame's row (frames_record) is written when its write has
 * finished; write_ms is the writer's time, total_ms the main thread's
 * time for the frame (send, wait for the image, wait for the previous
 * write), so the totals add up to the run's wall time.
 */
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

#include "comm_pvm.h"
#include "master.h"

enum { JOB_NONE, JOB_WRITE, JOB_RESERVE };

struct master_writer {
    pthread_t th;
    pthread_mutex_t mu;
    pthread_cond_t cv;
    int job;                /* a frame is handed over, not yet written
                               (JOB_WRITE), or the buffers are to be
                               made ready (JOB_RESERVE) */
    int done;               /* the job is written (rc, err, write_ms) */
    int quit;               /* the thread shall end */
    /* the job, owned by the writer from hand-over to done */
    char name[2100];
    msg_image img;          /* rgba points into buf */
    scene s;                /* copy: the look the frame was rendered with */
    void *buf;              /* owned: receive buffer holding img */
    size_t cap;
    png_out *png;           /* owned: the PNG encoder's buffers and
                               compressor, used by the thread only */
    master *m;              /* borrowed, only m->o is read by the thread */
    master_cost cost;       /* the frame's (the writer fills write_*) */
    int rc;
    char err[2400];
    int rw, rh, rch;        /* JOB_RESERVE: the first frame's size */
};

/* The receive buffer's size for a w x h frame: room for float RGBA and
 * a header, whatever PE 0 sends. */
static size_t recv_cap(int w, int h)
{
    return (size_t)w * (size_t)h * 16 + 4096;
}

/* The writer's receive buffer for width x height frames, made and every
 * page touched once, if it has none yet.  Returns 0, or -1 when out of
 * memory. */
static int buf_touch(master_writer *w, int width, int height)
{
    size_t cap = recv_cap(width, height);

    if (w->buf != NULL)
        return 0;
    if ((w->buf = malloc(cap)) == NULL)
        return -1;
    memset(w->buf, 0, cap);
    w->cap = cap;
    return 0;
}

/* JOB_RESERVE, in the writer thread while the PEs classify and render
 * the first frame: the receive buffer and the PNG encoder's buffers
 * made and touched, where the first frame's hand-over and write would
 * pay a first touch of every page (about 20 us a page here,
 * common/pvm-notes.md §3.2).  Failing here is not an error: the first
 * write makes them then. */
static void writer_reserve(master_writer *w)
{
    png_out_reserve(w->png, w->rw, w->rh, w->rch);
    (void)buf_touch(w, w->rw, w->rh);
}

static void *writer_main(void *arg)
{
    master_writer *w = arg;
    int job;

    pthread_mutex_lock(&w->mu);
    for (;;) {
        while (!w->job && !w->quit)
            pthread_cond_wait(&w->cv, &w->mu);
        if (!w->job)
            break;
        job = w->job;
        pthread_mutex_unlock(&w->mu);
        if (job == JOB_RESERVE) {
            writer_reserve(w);
            pthread_mutex_lock(&w->mu);
            w->job = JOB_NONE;
            pthread_cond_broadcast(&w->cv);
            continue;
        }
        {
            double t0 = clk_mono_ms(), c0 = clk_cpu_ms();
            w->err[0] = '\0';
            w->rc = frames_write(w->m, w->png, w->name, &w->img, &w->s,
                                 w->err, sizeof w->err);
            w->cost.write_ms = clk_mono_ms() - t0;
            w->cost.write_cpu_ms = clk_cpu_ms() - c0;
        }
        pthread_mutex_lock(&w->mu);
        w->job = JOB_NONE;
        w->done = 1;
        pthread_cond_broadcast(&w->cv);
    }
    pthread_mutex_unlock(&w->mu);
    return NULL;
}

/* Start the writer thread; dies on failure. */
static master_writer *writer_get(master *m)
{
    master_writer *w;

    if (m->writer)
        return m->writer;
    w = calloc(1, sizeof *w);
    if (w == NULL)
        master_die(m, "out of memory");
    w->m = m;
    w->png = png_out_new();
    if (w->png == NULL)
        master_die(m, "out of memory");
    pthread_mutex_init(&w->mu, NULL);
    pthread_cond_init(&w->cv, NULL);
    if (pthread_create(&w->th, NULL, writer_main, w) != 0) {
        png_out_free(w->png);
        free(w);
        master_die(m, "cannot start the frame writer thread");
    }
    m->writer = w;
    return w;
}

/* Wait until the frame handed over last is written.  Returns 0, or -1
 * with the write's error in w->err (the frame's row is then not
 * recorded). */
static int writer_wait(master_writer *w)
{
    pthread_mutex_lock(&w->mu);
    while (w->job)
        pthread_cond_wait(&w->cv, &w->mu);
    pthread_mutex_unlock(&w->mu);
    return w->done && w->rc != 0 ? -1 : 0;
}

int writer_flush(master *m)
{
    master_writer *w = m->writer;

    if (w == NULL || (!w->done && !w->job))
        return 0;
    if (writer_wait(w) != 0) {
        w->done = 0;
        master_die(m, "frame %d: %s", w->img.frame, w->err);
    }
    if (w->done) {
        w->done = 0;
        frames_record(m, &w->img, &w->cost);
        frames_progress(m);
    }
    return 0;
}

void writer_submit(master *m, const char *name, msg_image *img,
                   const scene *s, double t0, double c0)
{
    master_writer *w = writer_get(m);

    writer_flush(m);
    /* the first frame, with no writer_start before it (or its
     * reservation failed): the next receive would go to a fresh buffer,
     * and a first touch costs about 20 us a page here
     * (common/pvm-notes.md §3.2): frame 1 waited 30 ms longer than the
     * median at 512^2, 77 ms at 1024^2.  Touch it now. */
    if (buf_touch(w, img->width, img->height))
        master_die(m, "out of memory for a %zu-byte receive buffer",
                   recv_cap(img->width, img->height));
    /* the writer takes the bytes img points into; the next receive goes
     * to the buffer of the frame just written */
    {
        const unsigned char *at = commpvm_last_payload(m->c);
        size_t off_f = img->rgba ? (size_t)((const unsigned char *)img->rgba
                                            - at) : 0;
        size_t off_8 = img->pix8 ? (size_t)(img->pix8 - at) : 0;

        if (commpvm_buf_swap(m->c, &w->buf, &w->cap))
            master_die(m, "frame %d: %s", img->frame, m->c->err);
        w->img = *img;
        /* the same bytes, now in w->buf */
        if (img->rgba)
            w->img.rgba = (const float *)(void *)((unsigned char *)w->buf
                                                  + off_f);
        if (img->pix8)
            w->img.pix8 = (unsigned char *)w->buf + off_8;
    }
    snprintf(w->name, sizeof w->name, "%s", name);
    w->s = *s;
    w->cost.total_ms = clk_mono_ms() - t0;
    w->cost.main_cpu_ms = clk_cpu_ms() - c0;
    pthread_mutex_lock(&w->mu);
    w->job = JOB_WRITE;
    pthread_cond_broadcast(&w->cv);
    pthread_mutex_unlock(&w->mu);
}

void writer_start(master *m, int width, int height, int channels)
{
    master_writer *w;

    if (m->writer)
        return;
    w = writer_get(m);
    pthread_mutex_lock(&w->mu);
    w->rw = width;
    w->rh = height;
    w->rch = channels;
    w->job = JOB_RESERVE;
    pthread_cond_broadcast(&w->cv);
    pthread_mutex_unlock(&w->mu);
}

void writer_stop(master *m)
{
    master_writer *w = m->writer;

    if (w == NULL)
        return;
    /* a write in progress finishes (its temporary file is renamed or
     * removed) before the process goes on to exit */
    writer_wait(w);
    pthread_mutex_lock(&w->mu);
    w->quit = 1;
    pthread_cond_broadcast(&w->cv);
    pthread_mutex_unlock(&w->mu);
    pthread_join(w->th, NULL);
    pthread_mutex_destroy(&w->mu);
    pthread_cond_destroy(&w->cv);
    png_out_free(w->png);
    free(w->buf);
    free(w);
    m->writer = NULL;
}
