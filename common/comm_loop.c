/*
 * comm_loop.c: an in-process communicator for unit tests.  Each of the
 * size ranks (and the master) owns a mailbox, a queue of messages guarded
 * by a mutex and a condition variable; comm_loop_run starts one thread
 * per rank.  Matching follows PVM: the first queued message whose source
 * and tag fit is returned, so messages from one sender keep their order.
 *
 * Also holds the transport-independent comm_send/comm_recv wrappers.
 */
#include <errno.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "clock.h"
#include "comm.h"

typedef struct loop_msg {
    struct loop_msg *next;
    int src;                    /* sender rank or COMM_MASTER */
    int tag;
    size_t len;
    unsigned char *data;        /* owned */
} loop_msg;

typedef struct loop_box {
    pthread_mutex_t mu;
    pthread_cond_t cv;
    loop_msg *head, *tail;      /* owned queue */
    int dead;                   /* a rank's thread failed: receives that
                                   find nothing return PEER_DIED */
} loop_box;

typedef struct loop_ep {
    comm c;                     /* first: a comm* is a loop_ep* */
    comm_loop *lp;              /* borrowed back pointer */
    unsigned char *last;        /* payload of the last recv, owned */
    unsigned char *room;        /* loop_space's, owned until sent */
    size_t room_len;
    int room_dest;
} loop_ep;

struct comm_loop {
    int size;
    loop_box *box;              /* size + 1 boxes; [size] = master */
    loop_ep *ep;                /* size + 1 endpoints */
};

static int box_index(const comm_loop *lp, int rank)
{
    if (rank == COMM_MASTER)
        return lp->size;
    if (rank >= 0 && rank < lp->size)
        return rank;
    return -1;
}

static int loop_send(comm *c, int dest, int tag, const void *buf,
                     size_t len)
{
    loop_ep *ep = (loop_ep *)c;
    int bi = box_index(ep->lp, dest);
    loop_msg *m;
    loop_box *b;

    if (bi < 0 || tag < 1 || tag > COMM_TAG_MAX) {
        snprintf(c->err, sizeof c->err,
                 "send: bad destination %d or tag %d (expected rank "
                 "0..%d or master, tag 1..%d)", dest, tag,
                 ep->lp->size - 1, COMM_TAG_MAX);
        return COMM_ERR_ARG;
    }
    m = calloc(1, sizeof *m);
    if (m == NULL)
        return COMM_ERR_NOMEM;
    if (buf == ep->room && buf != NULL && dest == ep->room_dest
        && len <= ep->room_len) {
        m->data = ep->room;     /* built in place: queued as it is */
        ep->room = NULL;
    } else {
        m->data = malloc(len ? len : 1);
        if (m->data == NULL) {
            free(m);
            return COMM_ERR_NOMEM;
        }
        if (len)
            memcpy(m->data, buf, len);
    }
    free(ep->room);             /* a room not sent is dropped */
    ep->room = NULL;
    m->len = len;
    m->src = c->rank;
    m->tag = tag;
    b = &ep->lp->box[bi];
    pthread_mutex_lock(&b->mu);
    if (b->tail)
        b->tail->next = m;
    else
        b->head = m;
    b->tail = m;
    pthread_cond_broadcast(&b->cv);
    pthread_mutex_unlock(&b->mu);
    return 0;
}

/* comm.send_space: the message's own storage, queued without a copy
 * by the send that follows. */
static void *loop_space(comm *c, int dest, size_t len)
{
    loop_ep *ep = (loop_ep *)c;

    free(ep->room);
    ep->room = malloc(len ? len : 1);
    ep->room_len = len;
    ep->room_dest = dest;
    return ep->room;
}

/* Unlink and return the first message matching src/tag, or NULL. */
static loop_msg *box_take(loop_box *b, int src, int tag)
{
    loop_msg *m, *prev = NULL;

    for (m = b->head; m; prev = m, m = m->next) {
        if ((src == COMM_ANY || m->src == src)
            && (tag == COMM_ANY || m->tag == tag)) {
            if (prev)
                prev->next = m->next;
            else
                b->head = m->next;
            if (b->tail == m)
                b->tail = prev;
            return m;
        }
    }
    return NULL;
}

static int loop_recv(comm *c, int src, int tag, int timeout_ms, void **buf,
                     size_t *len, int *from, int *got_tag)
{
    loop_ep *ep = (loop_ep *)c;
    loop_box *b = &ep->lp->box[box_index(ep->lp, c->rank)];
    struct timespec until;
    loop_msg *m;
    int rc = 0;

    if (timeout_ms >= 0)
        clk_deadline(&until, timeout_ms);
    pthread_mutex_lock(&b->mu);
    while ((m = box_take(b, src, tag)) == NULL && rc == 0) {
        if (b->dead)
            rc = COMM_ERR_PEER_DIED;
        else if (timeout_ms < 0)
            pthread_cond_wait(&b->cv, &b->mu);
        else if (pthread_cond_timedwait(&b->cv, &b->mu, &until)
                 == ETIMEDOUT)
            rc = COMM_ERR_TIMEOUT;
    }
    pthread_mutex_unlock(&b->mu);
    if (m == NULL && rc == COMM_ERR_PEER_DIED) {
        snprintf(c->err, sizeof c->err, "recv: a rank failed while "
                 "waiting for %d with tag %d", src, tag);
        return rc;
    }
    if (m == NULL) {
        snprintf(c->err, sizeof c->err,
                 "recv: nothing from %d with tag %d within %d ms", src,
                 tag, timeout_ms);
        return COMM_ERR_TIMEOUT;
    }
    free(ep->last);
    ep->last = m->data;
    *buf = m->data;
    *len = m->len;
    if (from)
        *from = m->src;
    if (got_tag)
        *got_tag = m->tag;
    free(m);
    return 0;
}

comm_loop *comm_loop_new(int size)
{
    comm_loop *lp;
    int i;

    if (size < 1)
        return NULL;
    lp = calloc(1, sizeof *lp);
    if (lp == NULL)
        return NULL;
    lp->size = size;
    lp->box = calloc((size_t)size + 1, sizeof *lp->box);
    lp->ep = calloc((size_t)size + 1, sizeof *lp->ep);
    if (lp->box == NULL || lp->ep == NULL) {
        free(lp->box);
        free(lp->ep);
        free(lp);
        return NULL;
    }
    for (i = 0; i <= size; i++) {
        pthread_mutex_init(&lp->box[i].mu, NULL);
        pthread_cond_init(&lp->box[i].cv, NULL);
        lp->ep[i].lp = lp;
        lp->ep[i].c.rank = i == size ? COMM_MASTER : i;
        lp->ep[i].c.size = size;
        lp->ep[i].c.send = loop_send;
        lp->ep[i].c.recv = loop_recv;
        lp->ep[i].c.send_space = loop_space;
    }
    return lp;
}

void comm_loop_free(comm_loop *lp)
{
    int i;
    loop_msg *m, *n;

    if (lp == NULL)
        return;
    for (i = 0; i <= lp->size; i++) {
        for (m = lp->box[i].head; m; m = n) {
            n = m->next;
            free(m->data);
            free(m);
        }
        free(lp->ep[i].last);
        free(lp->ep[i].room);
        pthread_mutex_destroy(&lp->box[i].mu);
        pthread_cond_destroy(&lp->box[i].cv);
    }
    free(lp->box);
    free(lp->ep);
    free(lp);
}

comm *comm_loop_get(comm_loop *lp, int rank)
{
    int bi = box_index(lp, rank);
    return bi < 0 ? NULL : &lp->ep[bi].c;
}

typedef struct loop_job {
    int (*fn)(comm *c, void *arg);
    comm *c;
    comm_loop *lp;
    void *arg;
    int rc;
} loop_job;

/* A rank that fails wakes every blocked receive with PEER_DIED, as PVM's
 * task-exit notification does, so the others do not wait forever. */
static void *loop_thread(void *p)
{
    loop_job *j = p;
    int i;

    j->rc = j->fn(j->c, j->arg);
    if (j->rc != 0)
        for (i = 0; i <= j->lp->size; i++) {
            loop_box *b = &j->lp->box[i];
            pthread_mutex_lock(&b->mu);
            b->dead = 1;
            pthread_cond_broadcast(&b->cv);
            pthread_mutex_unlock(&b->mu);
        }
    return NULL;
}

int comm_loop_run(comm_loop *lp, int (*fn)(comm *c, void *arg),
                  void **args)
{
    loop_job *jobs;
    pthread_t *th;
    int i, rc = 0, started = 0;

    jobs = calloc((size_t)lp->size, sizeof *jobs);
    th = calloc((size_t)lp->size, sizeof *th);
    if (jobs == NULL || th == NULL) {
        free(jobs);
        free(th);
        return COMM_ERR_NOMEM;
    }
    for (i = 0; i < lp->size; i++) {
        jobs[i].fn = fn;
        jobs[i].c = &lp->ep[i].c;
        jobs[i].lp = lp;
        jobs[i].arg = args ? args[i] : NULL;
        if (pthread_create(&th[i], NULL, loop_thread, &jobs[i]) != 0) {
            rc = COMM_ERR_SYS;
            break;
        }
        started++;
    }
    for (i = 0; i < started; i++) {
        pthread_join(th[i], NULL);
        if (rc == 0 && jobs[i].rc != 0)
            rc = jobs[i].rc;
    }
    free(jobs);
    free(th);
    return rc;
}

/* ---- transport-independent wrappers ---- */

int comm_send(comm *c, int dest, int tag, const void *buf, size_t len)
{
    int rc = c->send(c, dest, tag, buf, len);
    if (rc == 0)
        c->bytes_sent += len;
    return rc;
}

void *comm_send_space(comm *c, int dest, size_t len)
{
    return c->send_space ? c->send_space(c, dest, len) : NULL;
}

int comm_recv(comm *c, int src, int tag, void **buf, size_t *len,
              int *from)
{
    return c->recv(c, src, tag, -1, buf, len, from, NULL);
}

int comm_recv_timed(comm *c, int src, int tag, int timeout_ms, void **buf,
                    size_t *len, int *from, int *got_tag)
{
    return c->recv(c, src, tag, timeout_ms, buf, len, from, got_tag);
}
