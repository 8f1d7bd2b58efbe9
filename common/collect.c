/*
 * collect.c: rebroadcast tree and the zlib-compressed collect to PE 0
 * (collect.h).
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <zlib.h>

#include "collect.h"

int collect_tree_parent(int rank)
{
    int bit = 1;

    if (rank <= 0)
        return -1;
    while (bit * 2 <= rank)
        bit *= 2;
    return rank - bit;
}

int collect_tree_forward(comm *c, int tag, const void *buf, size_t len,
                         uint64_t *bytes)
{
    int mask = 1, rc;

    while (mask <= c->rank)
        mask *= 2;
    for (; c->rank + mask < c->size; mask *= 2) {
        rc = comm_send(c, c->rank + mask, tag, buf, len);
        if (rc)
            return rc;
        if (bytes)
            *bytes += len;
    }
    return 0;
}

void collect_init(collect *k)
{
    memset(k, 0, sizeof *k);
    msg_buf_init(&k->sb);
}

void collect_free(collect *k)
{
    msg_buf_free(&k->sb);
    free(k->z);
    free(k->rows);
    memset(k, 0, sizeof *k);
}

/* Grow a scratch buffer, by a quarter more than asked: pieces change
 * size with the view, and every fresh page costs a first touch
 * (common/pvm-notes.md §3.2); 0 or -1. */
static int grow(void **p, size_t *cap, size_t need)
{
    void *q;
    if (need <= *cap)
        return 0;
    need += need / 4;
    q = realloc(*p, need);
    if (q == NULL)
        return -1;
    *p = q;
    *cap = need;
    return 0;
}

int collect_send(collect *k, comm *c, int frame, const float *img, int w,
                 const bswap_rect *data, int use_zlib, const msg_timing *t)
{
    msg_piece m;
    msg_buf room, *sb;
    size_t raw, rw, y, row, stride;
    const void *payload;
    int rc;

    memset(&m, 0, sizeof m);
    m.frame = frame;
    m.pe = c->rank;
    if (!bswap_rect_empty(data)) {
        m.x0 = data->x0;
        m.y0 = data->y0;
        m.x1 = data->x1;
        m.y1 = data->y1;
    }
    rw = (size_t)(m.x1 - m.x0) * 4;
    raw = rw * (size_t)(m.y1 - m.y0) * sizeof(float);
    m.raw_len = raw;
    /* raw: the rect's rows go straight from the image into the message */
    payload = img + ((size_t)m.y0 * (size_t)w + (size_t)m.x0) * 4;
    row = rw * sizeof(float);
    stride = (size_t)w * 4 * sizeof(float);
    m.data_len = raw;
    if (use_zlib && raw > 0) {
        uLongf zl = compressBound((uLong)raw);
        /* zlib: the rows contiguously first */
        if (grow((void **)&k->rows, &k->rowscap, raw)) {
            snprintf(k->err, sizeof k->err, "collect: no memory for %zu "
                     "bytes", raw);
            return COMM_ERR_NOMEM;
        }
        for (y = (size_t)m.y0; y < (size_t)m.y1; y++)
            memcpy(k->rows + (y - (size_t)m.y0) * rw,
                   img + (y * (size_t)w + (size_t)m.x0) * 4, row);
        if (grow((void **)&k->z, &k->zcap, zl)) {
            snprintf(k->err, sizeof k->err, "collect: no memory for %lu "
                     "bytes", (unsigned long)zl);
            return COMM_ERR_NOMEM;
        }
        if (compress2(k->z, &zl, (const Bytef *)k->rows, (uLong)raw, 1)
            != Z_OK) {
            snprintf(k->err, sizeof k->err, "collect: zlib compress of "
                     "%zu bytes failed", raw);
            return COMM_ERR_SYS;
        }
        m.zlib = 1;
        m.data_len = zl;
        payload = k->z;
        row = stride = zl;
    }
    m.t = *t;
    /* the message counts its own bytes */
    m.t.collect_bytes = msg_piece_size(&m);
    if (m.t.collect_bytes == 0) {
        snprintf(k->err, sizeof k->err, "collect: no memory to pack");
        return COMM_ERR_NOMEM;
    }
    /* packed straight into the transport's room when it has one */
    sb = msg_buf_into(&room, comm_send_space(c, 0, m.t.collect_bytes),
                      m.t.collect_bytes, &k->sb);
    if (msg_pack_piece(sb, &m, payload, row, stride)) {
        snprintf(k->err, sizeof k->err, "collect: no memory to pack");
        return COMM_ERR_NOMEM;
    }
    rc = comm_send(c, 0, MSG_TAG_PIECE, sb->p, sb->len);
    if (rc) {
        snprintf(k->err, sizeof k->err, "collect: send to pe 0: %s",
                 c->err);
        return rc;
    }
    k->bytes_sent = sb->len;
    return 0;
}

/* Copy rows of a rect (stride = rect width) into the w-wide image. */
static void place(float *out, int w, const msg_piece *m, const float *rows)
{
    size_t rw = (size_t)(m->x1 - m->x0) * 4, y;
    for (y = (size_t)m->y0; y < (size_t)m->y1; y++)
        memcpy(out + (y * (size_t)w + (size_t)m->x0) * 4,
               rows + (y - (size_t)m->y0) * rw, rw * sizeof(float));
}

/* Zero img (w x h RGBA floats) outside the rect r. */
static void clear_outside(float *img, int w, int h, const bswap_rect *r)
{
    size_t row = (size_t)w * 4, y;
    size_t y0 = 0, y1 = 0, x0 = 0, x1 = 0;

    if (!bswap_rect_empty(r)) {
        y0 = (size_t)r->y0, y1 = (size_t)r->y1;
        x0 = (size_t)r->x0 * 4, x1 = (size_t)r->x1 * 4;
    }
    memset(img, 0, y0 * row * sizeof(float));
    for (y = y0; y < y1; y++) {
        memset(img + y * row, 0, x0 * sizeof(float));
        memset(img + y * row + x1, 0, (row - x1) * sizeof(float));
    }
    memset(img + y1 * row, 0, ((size_t)h - y1) * row * sizeof(float));
}

int collect_gather(collect *k, comm *c, int frame, float *img,
                   const bswap_rect *own, int w, int h, msg_timing *times)
{
    unsigned char seen[MSG_MAX_PES];
    msg_piece m;
    int i, rc, from;
    char e[200];

    /* my rect stays where binary-swap left it */
    clear_outside(img, w, h, own);
    memset(seen, 0, sizeof seen);
    for (i = 1; i < c->size; i++) {
        void *buf;
        size_t len;
        const float *rows;

        rc = comm_recv(c, COMM_ANY, MSG_TAG_PIECE, &buf, &len, &from);
        if (rc) {
            snprintf(k->err, sizeof k->err, "collect: receive: %s",
                     c->err);
            return rc;
        }
        if (msg_unpack_piece(&m, buf, len, e, sizeof e)) {
            snprintf(k->err, sizeof k->err, "collect: from pe %d: %s",
                     from, e);
            return COMM_ERR_ARG;
        }
        if (m.pe != from || m.pe < 1 || m.pe >= c->size || seen[m.pe]
            || m.frame != frame || m.x1 > w || m.y1 > h) {
            snprintf(k->err, sizeof k->err, "collect: unexpected piece "
                     "(pe %d from rank %d, frame %d of %d, rect to %d,%d "
                     "in %dx%d)", m.pe, from, m.frame, frame, m.x1, m.y1,
                     w, h);
            return COMM_ERR_ARG;
        }
        seen[m.pe] = 1;
        if (times)
            times[m.pe] = m.t;
        if (m.raw_len == 0)
            continue;
        if (m.zlib) {
            uLongf rl = (uLongf)m.raw_len;
            if (grow((void **)&k->rows, &k->rowscap, (size_t)m.raw_len)) {
                snprintf(k->err, sizeof k->err, "collect: no memory");
                return COMM_ERR_NOMEM;
            }
            if (uncompress((Bytef *)k->rows, &rl, m.data,
                           (uLong)m.data_len) != Z_OK
                || rl != (uLongf)m.raw_len) {
                snprintf(k->err, sizeof k->err, "collect: piece of pe %d: "
                         "zlib data does not inflate to %llu bytes", m.pe,
                         (unsigned long long)m.raw_len);
                return COMM_ERR_ARG;
            }
            rows = k->rows;
        } else {
            rows = (const float *)m.data;
        }
        place(img, w, &m, rows);
    }
    return 0;
}
