/*
 * test_bswap.c: binary-swap (common/bswap.c), the rebroadcast tree and
 * the zlib collect (common/collect.c), run as the slave runs them
 * (pe_composite, common/pe.c), over the in-process communicator,
 * for P = 1..8 and odd image sizes (IceT-style sweeps).  Each PE holds a
 * synthetic layer (random premultiplied colours inside a random box,
 * sometimes empty); the gathered image must match a serial front-to-back
 * "over" of the layers in the same visibility order.  Tolerance 1e-5 per
 * channel: "over" is associative in exact arithmetic, so only float
 * rounding differs between the two evaluation orders (a few ulps of
 * values <= 1 over at most 8 layers).
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bswap.h"
#include "collect.h"
#include "comm.h"
#include "msg.h"
#include "pe.h"
#include "tap.h"

typedef struct setup {
    int P, w, h, use_zlib;
    int order[MSG_MAX_PES];         /* rank at visibility position k */
    float *layer[MSG_MAX_PES];      /* per rank, w*h*4 */
    bswap_rect box[MSG_MAX_PES];
    float *result;                  /* gathered at rank 0 */
    uint64_t bytes[MSG_MAX_PES];
    bswap_rect region[MSG_MAX_PES];
} setup;

static unsigned rng_state = 12345u;
static unsigned rng(void)
{
    rng_state = rng_state * 1103515245u + 12345u;
    return (rng_state >> 8) & 0xffffffu;
}
static float frand(void)
{
    return (float)rng() / (float)0x1000000;
}

/* One PE: the slave's own composite step (pe_composite: binary-swap,
 * then collect at PE 0) on its synthetic layer. */
static int pe_main(comm *c, void *arg)
{
    setup *s = arg;
    pe p;
    bswap_rect bb = s->box[c->rank];
    pe_opts o;
    int rc;

    memset(&o, 0, sizeof o);
    o.zlib = s->use_zlib;
    rc = pe_init(&p, c, &o);
    if (rc == 0)
        rc = pe_image_reserve(&p, s->w, s->h);
    if (rc == 0) {
        memcpy(p.img, s->layer[c->rank], (size_t)s->w * s->h * 16);
        rc = pe_composite(&p, 1, s->order, s->w, s->h, &bb);
    }
    if (rc == 0) {
        s->bytes[c->rank] = p.bs.bytes_sent;
        s->region[c->rank] = p.region;
        if (c->rank == 0)
            memcpy(s->result, p.img, (size_t)s->w * s->h * 16);
    }
    if (rc)
        fprintf(stderr, "pe %d: %s\n", c->rank, p.err);
    pe_free(&p);
    return rc;
}

/* Serial reference: front-to-back over of layers in visibility order. */
static void serial(const setup *s, float *ref)
{
    bswap_rect all = { 0, 0, s->w, s->h };
    int k;

    memset(ref, 0, (size_t)s->w * s->h * 16);
    for (k = s->P - 1; k >= 0; k--)
        bswap_over(ref, s->w, &all, s->layer[s->order[k]],
                   (size_t)s->w * 4, 1);
}

static void make_layers(setup *s)
{
    int i, x, y;

    for (i = 0; i < s->P; i++) {
        bswap_rect *r = &s->box[i];
        float *L = calloc((size_t)s->w * s->h, 16);
        s->layer[i] = L;
        if (rng() % 5 == 0) {       /* an empty brick */
            r->x0 = r->y0 = r->x1 = r->y1 = 0;
            continue;
        }
        r->x0 = (int)(rng() % (unsigned)s->w);
        r->y0 = (int)(rng() % (unsigned)s->h);
        r->x1 = r->x0 + 1 + (int)(rng() % (unsigned)(s->w - r->x0));
        r->y1 = r->y0 + 1 + (int)(rng() % (unsigned)(s->h - r->y0));
        for (y = r->y0; y < r->y1; y++)
            for (x = r->x0; x < r->x1; x++) {
                float *p = L + ((size_t)y * s->w + x) * 4;
                float a = frand();
                p[0] = a * frand();
                p[1] = a * frand();
                p[2] = a * frand();
                p[3] = a;
            }
    }
    /* random visibility order */
    for (i = 0; i < s->P; i++)
        s->order[i] = i;
    for (i = s->P - 1; i > 0; i--) {
        int j = (int)(rng() % (unsigned)(i + 1)), t = s->order[i];
        s->order[i] = s->order[j];
        s->order[j] = t;
    }
}

static void run_case(int P, int w, int h, int use_zlib)
{
    setup s;
    comm_loop *lp;
    void *args[MSG_MAX_PES];
    float *ref;
    double maxd = 0;
    size_t i, n = (size_t)w * h * 4;
    int rc, covered = 1, k;
    long area = 0;

    memset(&s, 0, sizeof s);
    s.P = P;
    s.w = w;
    s.h = h;
    s.use_zlib = use_zlib;
    make_layers(&s);
    s.result = malloc(n * 4);
    ref = malloc(n * 4);
    lp = comm_loop_new(P);
    for (k = 0; k < P; k++)
        args[k] = &s;
    rc = comm_loop_run(lp, pe_main, args);
    serial(&s, ref);
    for (i = 0; i < n; i++) {
        double d = fabs((double)s.result[i] - ref[i]);
        if (d > maxd || d != d)
            maxd = d != d ? 1e9 : d;
    }
    /* the regions of the remaining PEs tile the image exactly */
    for (k = 0; k < P; k++) {
        bswap_rect r = s.region[k];
        if (!bswap_rect_empty(&r))
            area += (long)(r.x1 - r.x0) * (r.y1 - r.y0);
    }
    covered = area == (long)w * h;
    tap_ok(rc == 0 && maxd <= 1e-5 && covered,
           "bswap+collect P=%d %dx%d zlib=%d: max diff %.3g (<= 1e-5), "
           "regions cover %ld of %d pixels", P, w, h, use_zlib, maxd, area,
           w * h);
    comm_loop_free(lp);
    for (k = 0; k < P; k++)
        free(s.layer[k]);
    free(s.result);
    free(ref);
}

static int tree_main(comm *c, void *arg)
{
    int *got = arg;
    void *buf;
    size_t len;
    int from, rc;
    char msg[32];

    if (c->rank == 0) {
        snprintf(msg, sizeof msg, "hello tree");
        rc = collect_tree_forward(c, MSG_TAG_FRAME, msg, strlen(msg) + 1,
                                  NULL);
        got[0] = rc == 0;
        return rc;
    }
    rc = comm_recv(c, collect_tree_parent(c->rank), MSG_TAG_FRAME, &buf,
                   &len, &from);
    if (rc)
        return rc;
    got[c->rank] = len == 11 && strcmp(buf, "hello tree") == 0
        && from == collect_tree_parent(c->rank);
    return collect_tree_forward(c, MSG_TAG_FRAME, buf, len, NULL);
}

static void run_tree(int P)
{
    comm_loop *lp = comm_loop_new(P);
    int got[MSG_MAX_PES], k, all = 1, rc;
    void *args[MSG_MAX_PES];

    memset(got, 0, sizeof got);
    for (k = 0; k < P; k++)
        args[k] = got;
    rc = comm_loop_run(lp, tree_main, args);
    for (k = 0; k < P; k++)
        all &= got[k];
    tap_ok(rc == 0 && all, "tree broadcast reaches all %d PEs once", P);
    comm_loop_free(lp);
}

/* comm_loop itself: per-sender order, tag matching, timeouts. */
static void test_loop(void)
{
    comm_loop *lp = comm_loop_new(2);
    comm *a = comm_loop_get(lp, 0), *b = comm_loop_get(lp, 1);
    void *buf;
    size_t len;
    int from, tag, rc, ok = 1;

    comm_send(a, 1, 5, "one", 4);
    comm_send(a, 1, 6, "two", 4);
    comm_send(a, 1, 5, "three", 6);
    rc = comm_recv_timed(b, 0, 6, 100, &buf, &len, &from, &tag);
    ok &= rc == 0 && strcmp(buf, "two") == 0 && from == 0 && tag == 6;
    rc = comm_recv(b, COMM_ANY, 5, &buf, &len, &from);
    ok &= rc == 0 && strcmp(buf, "one") == 0;
    rc = comm_recv(b, 0, COMM_ANY, &buf, &len, &from);
    ok &= rc == 0 && strcmp(buf, "three") == 0 && len == 6;
    tap_ok(ok && a->bytes_sent == 14, "comm_loop: tag matching keeps "
           "per-sender order, bytes counted (%llu)",
           (unsigned long long)a->bytes_sent);
    rc = comm_recv_timed(b, 0, 5, 50, &buf, &len, &from, &tag);
    tap_ok(rc == COMM_ERR_TIMEOUT, "comm_loop: empty mailbox times out");
    rc = comm_send(a, 7, 5, "x", 1);
    tap_ok(rc == COMM_ERR_ARG && strstr(a->err, "bad destination 7"),
           "comm_loop: bad rank rejected: %s", a->err);
    comm_loop_free(lp);
}

int main(void)
{
    static const int sizes[][2] = {
        { 1, 1 }, { 37, 23 }, { 64, 64 }, { 5, 101 }, { 129, 77 }
    };
    int P, i;
    bswap_rect a = { 2, 3, 10, 8 }, b = { 5, 0, 20, 4 }, r;

    test_loop();
    r = bswap_rect_and(&a, &b);
    tap_ok(r.x0 == 5 && r.y0 == 3 && r.x1 == 10 && r.y1 == 4,
           "rect intersection");
    r = bswap_rect_or(&a, &b);
    tap_ok(r.x0 == 2 && r.y0 == 0 && r.x1 == 20 && r.y1 == 8,
           "rect union");
    {
        float d[4] = { 0.2f, 0.1f, 0.0f, 0.5f }, s[4] = { 0.3f, 0, 0, 0.6f };
        bswap_rect one = { 0, 0, 1, 1 };
        bswap_over(d, 1, &one, s, 4, 1);
        tap_ok(fabsf(d[0] - (0.3f + 0.4f * 0.2f)) < 1e-6f
               && fabsf(d[3] - (0.6f + 0.4f * 0.5f)) < 1e-6f,
               "over: src in front, analytic value");
    }
    for (P = 1; P <= 8; P++)
        for (i = 0; i < (int)(sizeof sizes / sizeof sizes[0]); i++)
            run_case(P, sizes[i][0], sizes[i][1], (P + i) % 2);
    run_case(13, 67, 45, 1);
    run_case(16, 32, 31, 0);
    for (P = 1; P <= 9; P++)
        run_tree(P);
    return tap_done();
}
