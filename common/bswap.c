/*
 * bswap.c: binary-swap compositing for any P (see bswap.h; Ma et al.
 * 1994, with the "fold the extra PEs first" reduction to a power of two
 * that IceT also offers).  Coordinates are pixels of the shared sheared
 * intermediate image.
 */
#include <stdio.h>
#include <string.h>

#include "bswap.h"

int bswap_rect_empty(const bswap_rect *r)
{
    return r->x0 >= r->x1 || r->y0 >= r->y1;
}

bswap_rect bswap_rect_and(const bswap_rect *a, const bswap_rect *b)
{
    bswap_rect r;
    r.x0 = a->x0 > b->x0 ? a->x0 : b->x0;
    r.y0 = a->y0 > b->y0 ? a->y0 : b->y0;
    r.x1 = a->x1 < b->x1 ? a->x1 : b->x1;
    r.y1 = a->y1 < b->y1 ? a->y1 : b->y1;
    if (bswap_rect_empty(&r))
        r.x0 = r.y0 = r.x1 = r.y1 = 0;
    return r;
}

bswap_rect bswap_rect_or(const bswap_rect *a, const bswap_rect *b)
{
    bswap_rect r;
    if (bswap_rect_empty(a))
        return *b;
    if (bswap_rect_empty(b))
        return *a;
    r.x0 = a->x0 < b->x0 ? a->x0 : b->x0;
    r.y0 = a->y0 < b->y0 ? a->y0 : b->y0;
    r.x1 = a->x1 > b->x1 ? a->x1 : b->x1;
    r.y1 = a->y1 > b->y1 ? a->y1 : b->y1;
    return r;
}

void bswap_over(float *dst, int w, const bswap_rect *r, const float *src,
                size_t src_stride, int src_front)
{
    int x, y;

    if (bswap_rect_empty(r))
        return;
    for (y = r->y0; y < r->y1; y++) {
        float *d = dst + ((size_t)y * (size_t)w + (size_t)r->x0) * 4;
        const float *s = src + (size_t)(y - r->y0) * src_stride;
        for (x = r->x0; x < r->x1; x++, d += 4, s += 4) {
            if (src_front) {
                float k = 1.0f - s[3];
                d[0] = s[0] + k * d[0];
                d[1] = s[1] + k * d[1];
                d[2] = s[2] + k * d[2];
                d[3] = s[3] + k * d[3];
            } else {
                float k = 1.0f - d[3];
                d[0] = d[0] + k * s[0];
                d[1] = d[1] + k * s[1];
                d[2] = d[2] + k * s[2];
                d[3] = d[3] + k * s[3];
            }
        }
    }
}

void bswap_init(bswap *b, int tag_fold, int tag_swap)
{
    memset(b, 0, sizeof *b);
    b->tag_fold = tag_fold;
    b->tag_swap = tag_swap;
    msg_buf_init(&b->sb);
}

void bswap_free(bswap *b)
{
    msg_buf_free(&b->sb);
}

/* Halve r across its longer side; keep the first half if !second. */
static bswap_rect half_of(const bswap_rect *r, int second)
{
    bswap_rect h = *r;
    if (r->x1 - r->x0 >= r->y1 - r->y0) {
        int mid = r->x0 + (r->x1 - r->x0) / 2;
        if (second)
            h.x0 = mid;
        else
            h.x1 = mid;
    } else {
        int mid = r->y0 + (r->y1 - r->y0) / 2;
        if (second)
            h.y0 = mid;
        else
            h.y1 = mid;
    }
    return h;
}

static int pow2_floor(int P)
{
    int p = 1;
    while (p * 2 <= P)
        p *= 2;
    return p;
}

bswap_rect bswap_region_of(int pos, int P, int w, int h)
{
    bswap_rect r = { 0, 0, w, h }, none = { 0, 0, 0, 0 };
    int P2 = pow2_floor(P), extra = P - P2, idx, bit;

    if (pos < 2 * extra) {
        if (pos & 1)
            return none;
        idx = pos / 2;
    } else {
        idx = pos - extra;
    }
    for (bit = 1; bit < P2; bit <<= 1)
        r = half_of(&r, (idx & bit) != 0);
    return r;
}

/* Pack the rectangle of img into sb (empty): rect header then rows. */
static int pack_rect(msg_buf *sb, const float *img, int w,
                     const bswap_rect *r)
{
    int y;

    msg_put_header(sb, MSG_TAG_SWAP);
    msg_put_i32(sb, r->x0);
    msg_put_i32(sb, r->y0);
    msg_put_i32(sb, r->x1);
    msg_put_i32(sb, r->y1);
    if (!bswap_rect_empty(r))
        for (y = r->y0; y < r->y1; y++)
            msg_put_floats(sb,
                           img + ((size_t)y * (size_t)w + (size_t)r->x0) * 4,
                           (size_t)(r->x1 - r->x0) * 4);
    return sb->err ? COMM_ERR_NOMEM : 0;
}

/* Send my pixels of rect to rank dest, packed straight into the
 * transport's room for it when it has one (comm_send_space). */
static int send_rect(bswap *b, comm *c, int dest, int tag, const float *img,
                     int w, const bswap_rect *r)
{
    /* header (3 words), the rect (4), the pixels */
    size_t need = 7 * 4 + (bswap_rect_empty(r) ? 0
                           : (size_t)(r->x1 - r->x0)
                                 * (size_t)(r->y1 - r->y0) * 16);
    msg_buf room, *sb = msg_buf_into(&room, comm_send_space(c, dest, need),
                                     need, &b->sb);
    int rc = pack_rect(sb, img, w, r);
    if (rc) {
        snprintf(b->err, sizeof b->err, "binary-swap: no memory for a "
                 "%dx%d piece", r->x1 - r->x0, r->y1 - r->y0);
        return rc;
    }
    rc = comm_send(c, dest, tag, sb->p, sb->len);
    if (rc) {
        snprintf(b->err, sizeof b->err, "binary-swap: send to pe %d: %s",
                 dest, c->err);
        return rc;
    }
    b->bytes_sent += sb->len;
    return 0;
}

/* Receive a rect from src and composite it; the result rect (within
 * limit) goes to *got. */
static int recv_rect(bswap *b, comm *c, int src, int tag, float *img,
                     int w, const bswap_rect *limit, int src_front,
                     bswap_rect *got)
{
    void *buf;
    size_t len, need;
    msg_rd r;
    bswap_rect in;
    char e[160];
    int rc;

    rc = comm_recv(c, src, tag, &buf, &len, NULL);
    if (rc) {
        snprintf(b->err, sizeof b->err, "binary-swap: receive from pe %d: "
                 "%s", src, c->err);
        return rc;
    }
    msg_rd_init(&r, buf, len);
    if (msg_get_header(&r, MSG_TAG_SWAP, e, sizeof e)) {
        snprintf(b->err, sizeof b->err, "binary-swap: from pe %d: %s", src,
                 e);
        return COMM_ERR_ARG;
    }
    in.x0 = msg_get_i32(&r);
    in.y0 = msg_get_i32(&r);
    in.x1 = msg_get_i32(&r);
    in.y1 = msg_get_i32(&r);
    if (bswap_rect_empty(&in)) {
        got->x0 = got->y0 = got->x1 = got->y1 = 0;
        return 0;
    }
    {
        bswap_rect clip = bswap_rect_and(&in, limit);
        need = (size_t)(in.x1 - in.x0) * (size_t)(in.y1 - in.y0) * 16;
        if (r.err || clip.x0 != in.x0 || clip.y0 != in.y0
            || clip.x1 != in.x1 || clip.y1 != in.y1
            || len - r.pos != need) {
            snprintf(b->err, sizeof b->err, "binary-swap: from pe %d: bad "
                     "piece [%d,%d)x[%d,%d) of %zu bytes (expected inside "
                     "[%d,%d)x[%d,%d), %zu bytes)", src, in.x0, in.x1,
                     in.y0, in.y1, len - r.pos, limit->x0, limit->x1,
                     limit->y0, limit->y1, need);
            return COMM_ERR_ARG;
        }
    }
    bswap_over(img, w, &in, (const float *)(r.p + r.pos),
               (size_t)(in.x1 - in.x0) * 4, src_front);
    *got = in;
    return 0;
}

int bswap_run(bswap *b, comm *c, const int *order, float *img, int w,
              int h, bswap_rect *bbox, bswap_rect *region)
{
    int P = c->size, P2 = pow2_floor(P), extra = P - P2;
    int pos = -1, idx, k, bit, round, rc;
    int parts[MSG_MAX_PES];     /* rank of participant i (depth order) */
    bswap_rect reg = { 0, 0, w, h }, none = { 0, 0, 0, 0 }, got;

    b->bytes_sent = 0;
    b->rounds = 0;
    b->err[0] = '\0';
    if (P > MSG_MAX_PES) {
        snprintf(b->err, sizeof b->err, "binary-swap: %d PEs (expected at "
                 "most %d)", P, MSG_MAX_PES);
        return COMM_ERR_ARG;
    }
    for (k = 0; k < P; k++)
        if (order[k] == c->rank)
            pos = k;
    if (pos < 0) {
        snprintf(b->err, sizeof b->err, "binary-swap: rank %d missing from "
                 "the visibility order", c->rank);
        return COMM_ERR_ARG;
    }
    *bbox = bswap_rect_and(bbox, &reg);

    /* Fold: the back PE of each of the first 'extra' pairs hands its
     * whole non-empty rectangle to the front PE and drops out. */
    if (pos < 2 * extra) {
        if (pos & 1) {
            rc = send_rect(b, c, order[pos - 1], b->tag_fold, img, w, bbox);
            *region = none;
            *bbox = none;
            return rc;
        }
        rc = recv_rect(b, c, order[pos + 1], b->tag_fold, img, w, &reg, 0,
                       &got);
        if (rc)
            return rc;
        *bbox = bswap_rect_or(bbox, &got);
    }
    for (k = 0; k < P2; k++)
        parts[k] = k < extra ? order[2 * k] : order[k + extra];
    idx = pos < 2 * extra ? pos / 2 : pos - extra;

    for (bit = 1, round = 0; bit < P2; bit <<= 1, round++) {
        int partner = parts[idx ^ bit];
        int second = (idx & bit) != 0;
        bswap_rect keep = half_of(&reg, second);
        bswap_rect give = half_of(&reg, !second);
        bswap_rect out = bswap_rect_and(bbox, &give);

        rc = send_rect(b, c, partner, b->tag_swap + round, img, w, &out);
        if (rc)
            return rc;
        /* the partner is in front iff its block of positions is lower */
        rc = recv_rect(b, c, partner, b->tag_swap + round, img, w, &keep,
                       second, &got);
        if (rc)
            return rc;
        out = bswap_rect_and(bbox, &keep);
        *bbox = bswap_rect_or(&out, &got);
        reg = keep;
        b->rounds++;
    }
    *region = reg;
    return 0;
}
