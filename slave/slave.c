/*
 * slave.c: one PE of the parallel volume renderer (the T3D paper's
 * slave, over PVM 3).  Spawned by bin/master; a task is a slave iff
 * pvm_parent() > 0.
 *
 * Life: join the VM, ask to be told when the master exits, receive INIT
 * (rank, the PEs' tids, options, the doorbell cookie).  PE 0 opens the
 * doorbell and tells the master its port.  Then the setup-phase event
 * loop: PE 0 sleeps on the doorbell and receives each message from the
 * master; every PE passes each message on to its children in a
 * binomial tree over direct routes, then acts on it: VOLUME (read my
 * brick), FRAME (render, binary-swap, collect), QUIT: what a PE does
 * with each message is common/pe.c, which knows nothing of PVM.
 */
#include <malloc.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "comm_pvm.h"
#include "slave.h"

static void report(slave *s, int code, const char *text)
{
    msg_error e;
    msg_buf b;

    fprintf(stderr, "slave: pe %d: error: %s\n", s->init.rank, text);
    if (s->c == NULL)
        return;
    memset(&e, 0, sizeof e);
    e.pe = s->init.rank;
    e.code = code;
    snprintf(e.text, sizeof e.text, "%s", text);
    msg_buf_init(&b);
    if (msg_pack_error(&b, &e) == 0)
        comm_send(s->c, COMM_MASTER, MSG_TAG_ERROR, b.p, b.len);
    msg_buf_free(&b);
}

void slave_fail(slave *s, const char *fmt, ...)
{
    char text[512];
    va_list ap;

    va_start(ap, fmt);
    vsnprintf(text, sizeof text, fmt, ap);
    va_end(ap);
    report(s, 1, text);
    commpvm_exit();
    exit(1);
}

/* Receive one message from src (any tag); a dead master ends the PE. */
static void next_message(slave *s, int src, void **buf, size_t *len,
                         int *tag)
{
    int rc = comm_recv_timed(s->c, src, COMM_ANY, -1, buf, len, NULL, tag);

    if (rc == COMM_ERR_PEER_DIED) {
        fprintf(stderr, "slave: pe %d: the master exited; leaving\n",
                s->init.rank);
        commpvm_exit();
        exit(1);
    }
    if (rc)
        slave_fail(s, "receive from %s: %s",
                   src == COMM_MASTER ? "the master" : "the tree parent",
                   s->c->err);
}

/* Pass a message on down the tree, then act on it (common/pe.c);
 * returns 1 on QUIT, and ends the PE on an error. */
static int handle(slave *s, int tag, const void *buf, size_t len)
{
    int rc = pe_handle(&s->pe, tag, buf, len);

    if (rc < 0)
        slave_fail(s, "%s", s->pe.err);
    return rc == PE_QUIT;
}

/* handle for the message PE 0 took ahead (pe_ahead). */
static int handle_ahead(slave *s)
{
    int rc = pe_handle_ahead(&s->pe);

    if (rc < 0)
        slave_fail(s, "%s", s->pe.err);
    return rc == PE_QUIT;
}

static void setup(slave *s, const commpvm_self *self)
{
    comm *tmp;
    void *buf;
    size_t len;
    char err[512];
    int rc, tag;

    tmp = commpvm_comm_new(COMM_ANY, 0, NULL, self->parent, MSG_TAG_EXIT);
    if (tmp == NULL) {
        fprintf(stderr, "slave: error: out of memory\n");
        exit(1);
    }
    /* INIT is the master's first message; 60 s covers a slow spawn */
    rc = comm_recv_timed(tmp, COMM_MASTER, MSG_TAG_INIT, 60000, &buf, &len,
                         NULL, &tag);
    if (rc) {
        fprintf(stderr, "slave: error: no init message from the master "
                "t%x: %s\n", self->parent, tmp->err);
        commpvm_exit();
        exit(1);
    }
    if (msg_unpack_init(&s->init, buf, len, err, sizeof err)) {
        fprintf(stderr, "slave: error: %s\n", err);
        commpvm_exit();
        exit(1);
    }
    commpvm_comm_free(tmp);
    s->c = commpvm_comm_new(s->init.rank, s->init.size, s->init.tids,
                            self->parent, MSG_TAG_EXIT);
    if (s->c == NULL) {
        fprintf(stderr, "slave: error: out of memory\n");
        exit(1);
    }
    if (s->init.tids[s->init.rank] != self->tid || s->init.master_tid
        != self->parent)
        slave_fail(s, "init message for t%x (master t%x) received by t%x "
                   "(parent t%x)", s->init.tids[s->init.rank],
                   s->init.master_tid, self->tid, self->parent);
    if (commpvm_shm_set(s->c, (s->init.flags & MSG_F_SHM) != 0))
        slave_fail(s, "%s", s->c->err);
    if (commpvm_route_set((s->init.flags & MSG_F_DIRECT) != 0,
                          s->init.frag_size, err, sizeof err))
        slave_fail(s, "%s", err);
}

int main(int argc, char **argv)
{
    slave s;
    commpvm_self self;
    char err[512];
    int bfd = -1, quit = 0;

    (void)argc;
    (void)argv;
    /* common/pvm-notes.md §3.2: keep big message buffers out of mmap/munmap churn */
    mallopt(M_MMAP_THRESHOLD, 256 << 20);
    mallopt(M_TRIM_THRESHOLD, 256 << 20);
    setvbuf(stdout, NULL, _IOLBF, 0);
    memset(&s, 0, sizeof s);
    if (commpvm_enroll(&self, 0, err, sizeof err)) {
        fprintf(stderr, "slave: error: %s\n", err);
        return 1;
    }
    if (!self.is_slave) {
        fprintf(stderr, "slave: error: this program is a PE of bin/master "
                "and is spawned by it (pvm_parent() = %d); run 'master' "
                "instead\n", self.parent);
        commpvm_exit();
        return 2;
    }
    commpvm_notify_exit(&self.parent, 1, MSG_TAG_EXIT);
    s.remote = !commpvm_same_host(self.tid, self.parent);
    if (commpvm_host_of(self.tid, s.host, sizeof s.host) != 0
        && gethostname(s.host, sizeof s.host) != 0)
        snprintf(s.host, sizeof s.host, "?");
    s.host[sizeof s.host - 1] = '\0';
    setup(&s, &self);
    {
        pe_opts o;

        memset(&o, 0, sizeof o);
        /* on PE 0's host a piece crosses memory, faster than zlib
         * packs it */
        o.zlib = (s.init.flags & MSG_F_ZLIB) && s.init.rank != 0
            && ((s.init.flags & MSG_F_ZLIB_LOCAL)
                || !commpvm_same_host(self.tid, s.init.tids[0]));
        o.delay_ms = s.init.delay_ms;
        o.remote = s.remote;
        snprintf(o.host, sizeof o.host, "%s", s.host);
        if (pe_init(&s.pe, s.c, &o))
            slave_fail(&s, "%s", s.pe.err);
    }

    if (s.init.rank == 0) {
        msg_buf b;
        int lfd, port;
        /* loopback when the master shares my host; else every interface
         * (the cookie guards it) and my name as the virtual machine
         * knows it: the master's pvmd resolved that name to add this
         * host, so the master can resolve it too */
        char host[256] = "127.0.0.1";

        if (s.remote)
            snprintf(host, sizeof host, "%s", s.host);
        if (bell_listen(&lfd, &port, s.remote, err, sizeof err))
            slave_fail(&s, "%s", err);
        msg_buf_init(&b);
        if (msg_pack_bell(&b, port, host)
            || comm_send(s.c, COMM_MASTER, MSG_TAG_BELL, b.p, b.len))
            slave_fail(&s, "cannot send the doorbell port: %s", s.c->err);
        msg_buf_free(&b);
        bfd = bell_accept(lfd, s.init.cookie, 30000, err, sizeof err);
        close(lfd);
        if (bfd < 0)
            slave_fail(&s, "%s", err);
    }

    while (!quit) {
        void *buf;
        size_t len;
        int tag, rings, i;

        if (s.init.rank == 0) {
            /* sleep until the master rings; no polling */
            rings = bell_wait(bfd);
            if (rings == 0) {
                fprintf(stderr, "slave: pe 0: the doorbell closed (the "
                        "master exited); leaving\n");
                break;
            }
            if (rings < 0)
                slave_fail(&s, "doorbell read failed");
            /* a ring per message, also for one the frame before took
             * ahead and passed on already (pe_ahead) */
            for (i = 0; i < rings && !quit; i++) {
                if (pe_ahead(&s.pe)) {
                    quit = handle_ahead(&s);
                    continue;
                }
                next_message(&s, COMM_MASTER, &buf, &len, &tag);
                quit = handle(&s, tag, buf, len);
            }
        } else {
            next_message(&s, collect_tree_parent(s.init.rank), &buf, &len,
                         &tag);
            quit = handle(&s, tag, buf, len);
        }
    }
    if (bfd >= 0)
        close(bfd);
    if (s.init.flags & MSG_F_STATS) {
        commpvm_shm_stats st;
        commpvm_shm_stats_get(s.c, &st);
        fprintf(stderr, "slave: pe %d: shared memory: %llu payloads "
                "(%.1f MB), %llu big ones inline (slots held), %llu slot "
                "files made, %llu of the peers' mapped, %.1f MB mapped\n",
                s.init.rank, (unsigned long long)st.shm_msgs,
                (double)st.shm_bytes / 1e6,
                (unsigned long long)st.inline_msgs,
                (unsigned long long)st.slots_made,
                (unsigned long long)st.slots_opened,
                (double)st.mapped_bytes / 1e6);
    }
    pe_free(&s.pe);
    commpvm_comm_free(s.c);
    commpvm_exit();
    return 0;
}
