/*
 * msg.c: serialisation of the master/slave protocol (see msg.h).
 * Integers and floats are written little-endian byte by byte; float
 * arrays are copied in one piece on little-endian hosts.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "msg.h"

/* ---- writer ---- */

void msg_buf_init(msg_buf *b)
{
    memset(b, 0, sizeof *b);
}

void msg_buf_free(msg_buf *b)
{
    if (!b->fixed)
        free(b->p);
    memset(b, 0, sizeof *b);
}

msg_buf *msg_buf_into(msg_buf *tmp, void *space, size_t cap, msg_buf *own)
{
    if (space == NULL) {
        msg_buf_reset(own);
        return own;
    }
    memset(tmp, 0, sizeof *tmp);
    tmp->p = space;
    tmp->cap = cap;
    tmp->fixed = 1;
    return tmp;
}

void msg_buf_reset(msg_buf *b)
{
    b->len = 0;
    b->err = 0;
}

unsigned char *msg_put_space(msg_buf *b, size_t n)
{
    unsigned char *q;

    if (b->err)
        return NULL;
    if (b->len + n > b->cap && b->fixed) {
        b->err = 1;
        return NULL;
    }
    if (b->len + n > b->cap) {
        size_t cap = b->cap ? b->cap : 256;
        while (cap < b->len + n)
            cap *= 2;
        q = realloc(b->p, cap);
        if (q == NULL) {
            b->err = 1;
            return NULL;
        }
        b->p = q;
        b->cap = cap;
    }
    q = b->p + b->len;
    b->len += n;
    return q;
}

void msg_put_u32(msg_buf *b, uint32_t v)
{
    unsigned char *q = msg_put_space(b, 4);
    if (q) {
        q[0] = (unsigned char)v;
        q[1] = (unsigned char)(v >> 8);
        q[2] = (unsigned char)(v >> 16);
        q[3] = (unsigned char)(v >> 24);
    }
}

void msg_put_i32(msg_buf *b, int32_t v)
{
    msg_put_u32(b, (uint32_t)v);
}

void msg_put_u64(msg_buf *b, uint64_t v)
{
    msg_put_u32(b, (uint32_t)v);
    msg_put_u32(b, (uint32_t)(v >> 32));
}

void msg_put_f32(msg_buf *b, float v)
{
    uint32_t u;
    memcpy(&u, &v, 4);
    msg_put_u32(b, u);
}

void msg_put_f64(msg_buf *b, double v)
{
    uint64_t u;
    memcpy(&u, &v, 8);
    msg_put_u64(b, u);
}

void msg_put_bytes(msg_buf *b, const void *p, size_t n)
{
    unsigned char *q = msg_put_space(b, n);
    if (q && n)
        memcpy(q, p, n);
}

void msg_put_floats(msg_buf *b, const float *v, size_t n)
{
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
    msg_put_bytes(b, v, n * 4);
#else
    size_t i;
    for (i = 0; i < n; i++)
        msg_put_f32(b, v[i]);
#endif
}

void msg_put_str(msg_buf *b, const char *s)
{
    size_t n = strlen(s);
    msg_put_u32(b, (uint32_t)n);
    msg_put_bytes(b, s, n);
}

void msg_put_header(msg_buf *b, int kind)
{
    msg_put_u32(b, MSG_MAGIC);
    msg_put_u32(b, MSG_VERSION);
    msg_put_u32(b, (uint32_t)kind);
}

/* ---- reader ---- */

void msg_rd_init(msg_rd *r, const void *p, size_t len)
{
    r->p = p;
    r->len = len;
    r->pos = 0;
    r->err = 0;
}

const unsigned char *msg_get_span(msg_rd *r, size_t n)
{
    const unsigned char *q;

    if (r->err || n > r->len - r->pos) {
        r->err = 1;
        return NULL;
    }
    q = r->p + r->pos;
    r->pos += n;
    return q;
}

uint32_t msg_get_u32(msg_rd *r)
{
    const unsigned char *q = msg_get_span(r, 4);
    if (q == NULL)
        return 0;
    return (uint32_t)q[0] | (uint32_t)q[1] << 8 | (uint32_t)q[2] << 16
        | (uint32_t)q[3] << 24;
}

int32_t msg_get_i32(msg_rd *r)
{
    return (int32_t)msg_get_u32(r);
}

uint64_t msg_get_u64(msg_rd *r)
{
    uint64_t lo = msg_get_u32(r);
    uint64_t hi = msg_get_u32(r);
    return lo | hi << 32;
}

float msg_get_f32(msg_rd *r)
{
    uint32_t u = msg_get_u32(r);
    float v;
    memcpy(&v, &u, 4);
    return v;
}

double msg_get_f64(msg_rd *r)
{
    uint64_t u = msg_get_u64(r);
    double v;
    memcpy(&v, &u, 8);
    return v;
}

void msg_get_bytes(msg_rd *r, void *out, size_t n)
{
    const unsigned char *q = msg_get_span(r, n);
    if (q && n)
        memcpy(out, q, n);
    else if (n)
        memset(out, 0, n);
}

void msg_get_floats(msg_rd *r, float *out, size_t n)
{
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
    if (n > (SIZE_MAX / 4)) {
        r->err = 1;
        return;
    }
    msg_get_bytes(r, out, n * 4);
#else
    size_t i;
    for (i = 0; i < n; i++)
        out[i] = msg_get_f32(r);
#endif
}

void msg_get_str(msg_rd *r, char *out, size_t cap)
{
    uint32_t n = msg_get_u32(r);
    const unsigned char *q;

    out[0] = '\0';
    if (r->err)
        return;
    if ((size_t)n >= cap) {
        r->err = 1;
        return;
    }
    q = msg_get_span(r, n);
    if (q == NULL)
        return;
    memcpy(out, q, n);
    out[n] = '\0';
}

const char *msg_tag_name(int tag)
{
    static const char *const names[] = {
        "none", "exit", "init", "bell", "volume", "frame", "quit",
        "piece", "image", "error", "fold"
    };
    if (tag >= 0 && tag < (int)(sizeof names / sizeof names[0]))
        return names[tag];
    if (tag >= MSG_TAG_SWAP && tag < MSG_TAG_COUNT)
        return "swap";
    return "?";
}

int msg_get_header(msg_rd *r, int kind, char *err, size_t errlen)
{
    uint32_t magic = msg_get_u32(r);
    uint32_t version = msg_get_u32(r);
    uint32_t k = msg_get_u32(r);

    if (r->err) {
        snprintf(err, errlen, "%s message: truncated header (%zu bytes, "
                 "expected at least 12)", msg_tag_name(kind), r->len);
        return -1;
    }
    if (magic != MSG_MAGIC) {
        snprintf(err, errlen, "%s message: bad magic 0x%08x (expected "
                 "0x%08x)", msg_tag_name(kind), (unsigned)magic,
                 (unsigned)MSG_MAGIC);
        return -1;
    }
    if (version != MSG_VERSION) {
        snprintf(err, errlen, "%s message: protocol version %u (expected "
                 "%u; master and slave from different builds?)",
                 msg_tag_name(kind), (unsigned)version,
                 (unsigned)MSG_VERSION);
        return -1;
    }
    if ((int)k != kind) {
        snprintf(err, errlen, "%s message: kind %u ('%s') (expected %d)",
                 msg_tag_name(kind), (unsigned)k, msg_tag_name((int)k),
                 kind);
        return -1;
    }
    return 0;
}

/* Helpers for unpack: range checks that fill err and return -1. */
static int bad_int(char *err, size_t errlen, const char *what,
                   const char *field, long v, long lo, long hi)
{
    snprintf(err, errlen, "%s message: bad '%s': %ld (expected %ld..%ld)",
             what, field, v, lo, hi);
    return -1;
}

static int check_end(msg_rd *r, const char *what, char *err, size_t errlen)
{
    if (r->err) {
        snprintf(err, errlen, "%s message: truncated (%zu bytes)", what,
                 r->len);
        return -1;
    }
    if (r->pos != r->len) {
        snprintf(err, errlen, "%s message: %zu trailing bytes (length %zu, "
                 "expected %zu)", what, r->len - r->pos, r->len, r->pos);
        return -1;
    }
    return 0;
}

static int finish(msg_buf *b)
{
    return b->err ? -1 : 0;
}

/* ---- init ---- */

int msg_pack_init(msg_buf *b, const msg_init *m)
{
    int i;

    msg_buf_reset(b);
    msg_put_header(b, MSG_TAG_INIT);
    msg_put_i32(b, m->rank);
    msg_put_i32(b, m->size);
    msg_put_i32(b, m->master_tid);
    for (i = 0; i < m->size && i < MSG_MAX_PES; i++)
        msg_put_i32(b, m->tids[i]);
    msg_put_u32(b, m->flags);
    msg_put_i32(b, m->frag_size);
    msg_put_i32(b, m->delay_ms);
    msg_put_bytes(b, m->cookie, MSG_COOKIE_LEN);
    return finish(b);
}

int msg_unpack_init(msg_init *m, const void *buf, size_t len, char *err,
                    size_t errlen)
{
    msg_rd r;
    int i;

    memset(m, 0, sizeof *m);
    msg_rd_init(&r, buf, len);
    if (msg_get_header(&r, MSG_TAG_INIT, err, errlen))
        return -1;
    m->rank = msg_get_i32(&r);
    m->size = msg_get_i32(&r);
    m->master_tid = msg_get_i32(&r);
    if (r.err)
        return check_end(&r, "init", err, errlen);
    if (m->size < 1 || m->size > MSG_MAX_PES)
        return bad_int(err, errlen, "init", "size", m->size, 1,
                       MSG_MAX_PES);
    if (m->rank < 0 || m->rank >= m->size)
        return bad_int(err, errlen, "init", "rank", m->rank, 0,
                       m->size - 1);
    for (i = 0; i < m->size; i++)
        m->tids[i] = msg_get_i32(&r);
    m->flags = msg_get_u32(&r);
    m->frag_size = msg_get_i32(&r);
    m->delay_ms = msg_get_i32(&r);
    msg_get_bytes(&r, m->cookie, MSG_COOKIE_LEN);
    if (check_end(&r, "init", err, errlen))
        return -1;
    if (m->frag_size < 0 || m->frag_size > 1048576)
        return bad_int(err, errlen, "init", "frag_size", m->frag_size, 0,
                       1048576);
    if (m->delay_ms < 0 || m->delay_ms > 600000)
        return bad_int(err, errlen, "init", "delay_ms", m->delay_ms, 0,
                       600000);
    if (m->flags & ~(unsigned)MSG_F_ALL)
        return bad_int(err, errlen, "init", "flags", (long)m->flags, 0,
                       MSG_F_ALL);
    return 0;
}

/* ---- bell ---- */

int msg_pack_bell(msg_buf *b, int port, const char *host)
{
    msg_buf_reset(b);
    msg_put_header(b, MSG_TAG_BELL);
    msg_put_i32(b, port);
    msg_put_str(b, host);
    return finish(b);
}

int msg_unpack_bell(int *port, char *host, size_t hostcap, const void *buf,
                    size_t len, char *err, size_t errlen)
{
    msg_rd r;

    msg_rd_init(&r, buf, len);
    if (msg_get_header(&r, MSG_TAG_BELL, err, errlen))
        return -1;
    *port = msg_get_i32(&r);
    msg_get_str(&r, host, hostcap);
    if (check_end(&r, "bell", err, errlen))
        return -1;
    if (*port < 1 || *port > 65535)
        return bad_int(err, errlen, "bell", "port", *port, 1, 65535);
    return 0;
}

/* ---- volume ---- */

int msg_pack_volume(msg_buf *b, const msg_volume *m)
{
    const vp_volfile *vf = &m->vf;
    int i, a;

    msg_buf_reset(b);
    msg_put_header(b, MSG_TAG_VOLUME);
    msg_put_str(b, vf->path);
    msg_put_str(b, vf->datapath);
    msg_put_i32(b, vf->format);
    msg_put_i32(b, vf->type);
    msg_put_i32(b, vf->file_type);
    msg_put_i32(b, vf->big_endian);
    msg_put_i32(b, vf->gzip);
    msg_put_u64(b, vf->offset);
    msg_put_u64(b, vf->zoffset);
    msg_put_f64(b, vf->slope);
    msg_put_f64(b, vf->inter);
    for (a = 0; a < 3; a++)
        msg_put_u64(b, vf->dim[a]);
    for (a = 0; a < 3; a++) {
        int c;
        msg_put_f64(b, vf->spacing[a]);
        msg_put_f64(b, vf->origin[a]);
        for (c = 0; c < 3; c++)
            msg_put_f64(b, vf->dir[a][c]);
    }
    msg_put_i32(b, vf->space);
    msg_put_i32(b, m->ghost);
    msg_put_i32(b, m->nbricks);
    for (i = 0; i < m->nbricks && i < MSG_MAX_PES; i++)
        for (a = 0; a < 3; a++) {
            msg_put_u64(b, m->lo[i][a]);
            msg_put_u64(b, m->hi[i][a]);
        }
    return finish(b);
}

int msg_unpack_volume(msg_volume *m, const void *buf, size_t len,
                      char *err, size_t errlen)
{
    vp_volfile *vf = &m->vf;
    msg_rd r;
    int i, a;

    memset(m, 0, sizeof *m);
    msg_rd_init(&r, buf, len);
    if (msg_get_header(&r, MSG_TAG_VOLUME, err, errlen))
        return -1;
    msg_get_str(&r, vf->path, sizeof vf->path);
    msg_get_str(&r, vf->datapath, sizeof vf->datapath);
    vf->format = msg_get_i32(&r);
    vf->type = msg_get_i32(&r);
    vf->file_type = msg_get_i32(&r);
    vf->big_endian = msg_get_i32(&r);
    vf->gzip = msg_get_i32(&r);
    vf->offset = msg_get_u64(&r);
    vf->zoffset = msg_get_u64(&r);
    vf->slope = msg_get_f64(&r);
    vf->inter = msg_get_f64(&r);
    for (a = 0; a < 3; a++)
        vf->dim[a] = (size_t)msg_get_u64(&r);
    for (a = 0; a < 3; a++) {
        int c;
        vf->spacing[a] = msg_get_f64(&r);
        vf->origin[a] = msg_get_f64(&r);
        for (c = 0; c < 3; c++)
            vf->dir[a][c] = msg_get_f64(&r);
    }
    vf->space = msg_get_i32(&r);
    m->ghost = msg_get_i32(&r);
    m->nbricks = msg_get_i32(&r);
    if (r.err)
        return check_end(&r, "volume", err, errlen);
    if (vf->format <= VP_FMT_NONE || vf->format >= VP_FMT_COUNT)
        return bad_int(err, errlen, "volume", "format", vf->format, 1,
                       VP_FMT_COUNT - 1);
    if (vf->type <= VP_TYPE_NONE || vf->type >= VP_TYPE_COUNT)
        return bad_int(err, errlen, "volume", "type", vf->type, 1,
                       VP_TYPE_COUNT - 1);
    if (vf->file_type <= VP_FTYPE_NONE || vf->file_type >= VP_FTYPE_COUNT)
        return bad_int(err, errlen, "volume", "file_type", vf->file_type, 1,
                       VP_FTYPE_COUNT - 1);
    if (vf->gzip < VP_ZIP_NONE || vf->gzip >= VP_ZIP_COUNT)
        return bad_int(err, errlen, "volume", "gzip", vf->gzip, 0,
                       VP_ZIP_COUNT - 1);
    if (!isfinite(vf->slope) || vf->slope == 0 || !isfinite(vf->inter)) {
        snprintf(err, errlen, "bad 'volume' message: rescale slope %g, "
                 "intercept %g (expected finite, slope not 0)", vf->slope,
                 vf->inter);
        return -1;
    }
    for (a = 0; a < 3; a++)
        if (vf->dim[a] < 1 || vf->dim[a] > VP_MAX_DIM)
            return bad_int(err, errlen, "volume", "dim", (long)vf->dim[a],
                           1, VP_MAX_DIM);
    if (vf->space < VP_SPACE_NONE || vf->space >= VP_SPACE_COUNT)
        return bad_int(err, errlen, "volume", "space", vf->space, 0,
                       VP_SPACE_COUNT - 1);
    for (a = 0; a < 3; a++) {
        int c, ok = vf->spacing[a] > 0 && isfinite(vf->spacing[a]) &&
                    isfinite(vf->origin[a]);
        for (c = 0; c < 3; c++)
            ok = ok && isfinite(vf->dir[a][c]);
        if (!ok) {
            snprintf(err, errlen, "bad 'volume' message: axis %d geometry "
                     "not finite or spacing not positive", a);
            return -1;
        }
    }
    if (m->ghost < 0 || m->ghost > 8)
        return bad_int(err, errlen, "volume", "ghost", m->ghost, 0, 8);
    if (m->nbricks < 1 || m->nbricks > MSG_MAX_PES)
        return bad_int(err, errlen, "volume", "nbricks", m->nbricks, 1,
                       MSG_MAX_PES);
    for (i = 0; i < m->nbricks; i++)
        for (a = 0; a < 3; a++) {
            m->lo[i][a] = (size_t)msg_get_u64(&r);
            m->hi[i][a] = (size_t)msg_get_u64(&r);
            if (!r.err && (m->lo[i][a] >= m->hi[i][a]
                           || m->hi[i][a] > vf->dim[a])) {
                snprintf(err, errlen, "volume message: brick %d axis %d: "
                         "bad range [%zu, %zu) (expected lo < hi <= %zu)",
                         i, a, m->lo[i][a], m->hi[i][a], vf->dim[a]);
                return -1;
            }
        }
    return check_end(&r, "volume", err, errlen);
}

/* ---- frame ---- */

/* The frame's sections carry the settings of the renderer's table (vp.h)
 * in table order: MSG_FR_VIEW the entries of VP_PART_VIEW, MSG_FR_TF
 * those of VP_PART_TF.  Numbers go as their type (int32, float32,
 * float64) times the entry's count, a ramp as its point count then the
 * x and the y (or rgb) values, the lights as their count then direction
 * and colour each. */

static int clamp_count(int n, int max)
{
    return n < 0 ? 0 : n > max ? max : n;
}

static void put_setting(msg_buf *b, const vp_setting *s, const vp_params *p)
{
    const void *f = (const char *)p + s->offset;
    int i, n;

    switch (s->type) {
    case VP_SET_INT:
        for (i = 0; i < s->count; i++)
            msg_put_i32(b, ((const int *)f)[i]);
        break;
    case VP_SET_FLOAT:
        msg_put_floats(b, f, (size_t)s->count);
        break;
    case VP_SET_DOUBLE:
    case VP_SET_VIEW:
        for (i = 0; i < s->count; i++)
            msg_put_f64(b, ((const double *)f)[i]);
        break;
    case VP_SET_RAMP: {
        const vp_ramp *r = f;
        n = clamp_count(r->n, VP_MAX_RAMP);
        msg_put_i32(b, n);
        msg_put_floats(b, r->x, (size_t)n);
        msg_put_floats(b, r->y, (size_t)n);
        break;
    }
    case VP_SET_COLOR_RAMP: {
        const vp_color_ramp *r = f;
        n = clamp_count(r->n, VP_MAX_RAMP);
        msg_put_i32(b, n);
        msg_put_floats(b, r->x, (size_t)n);
        for (i = 0; i < n; i++)
            msg_put_floats(b, r->rgb[i], 3);
        break;
    }
    case VP_SET_LIGHTS:
        n = clamp_count(p->nlights, VP_MAX_LIGHTS);
        msg_put_i32(b, n);
        for (i = 0; i < n; i++) {
            msg_put_floats(b, p->lights[i].dir, 3);
            msg_put_floats(b, p->lights[i].rgb, 3);
        }
        break;
    default:
        break;
    }
}

/* Read one setting into p; a count out of range is refused before the
 * values are read.  0, or -1 with err. */
static int get_setting(msg_rd *r, const vp_setting *s, vp_params *p,
                       char *err, size_t errlen)
{
    void *f = (char *)p + s->offset;
    int i, n;

    switch (s->type) {
    case VP_SET_INT:
        for (i = 0; i < s->count; i++)
            ((int *)f)[i] = msg_get_i32(r);
        return 0;
    case VP_SET_FLOAT:
        msg_get_floats(r, f, (size_t)s->count);
        return 0;
    case VP_SET_DOUBLE:
    case VP_SET_VIEW:
        for (i = 0; i < s->count; i++)
            ((double *)f)[i] = msg_get_f64(r);
        return 0;
    default:
        break;
    }
    n = msg_get_i32(r);
    if (r->err)
        return 0;
    if (n < 0 || n > (s->type == VP_SET_LIGHTS ? VP_MAX_LIGHTS
                      : VP_MAX_RAMP))
        return bad_int(err, errlen, "frame", s->name, n, 0,
                       s->type == VP_SET_LIGHTS ? VP_MAX_LIGHTS
                       : VP_MAX_RAMP);
    if (s->type == VP_SET_RAMP) {
        vp_ramp *rp = f;
        memset(rp, 0, sizeof *rp);
        rp->n = n;
        msg_get_floats(r, rp->x, (size_t)n);
        msg_get_floats(r, rp->y, (size_t)n);
    } else if (s->type == VP_SET_COLOR_RAMP) {
        vp_color_ramp *cr = f;
        memset(cr, 0, sizeof *cr);
        cr->n = n;
        msg_get_floats(r, cr->x, (size_t)n);
        for (i = 0; i < n; i++)
            msg_get_floats(r, cr->rgb[i], 3);
    } else {
        memset(p->lights, 0, sizeof p->lights);
        p->nlights = n;
        for (i = 0; i < n; i++) {
            msg_get_floats(r, p->lights[i].dir, 3);
            msg_get_floats(r, p->lights[i].rgb, 3);
        }
    }
    return 0;
}

/* The table's part of a frame section. */
static unsigned part_of(unsigned what)
{
    return (what & MSG_FR_VIEW ? VP_PART_VIEW : 0u)
        | (what & MSG_FR_TF ? VP_PART_TF : 0u);
}

int msg_pack_frame(msg_buf *b, const msg_frame *f, const vp_params *p)
{
    const vp_setting *set;
    size_t n, i;
    unsigned part = part_of(f->what);

    msg_buf_reset(b);
    msg_put_header(b, MSG_TAG_FRAME);
    msg_put_i32(b, f->frame);
    msg_put_u32(b, f->what);
    msg_put_f64(b, f->t_sent);
    set = vp_settings(&n);
    for (i = 0; i < n; i++)
        if (set[i].part & part)
            put_setting(b, &set[i], p);
    if (f->what & MSG_FR_OWN) {
        int k, a;
        msg_put_i32(b, f->nown);
        for (k = 0; k < f->nown && k < MSG_MAX_PES; k++)
            for (a = 0; a < 3; a++) {
                msg_put_u64(b, f->own_lo[k][a]);
                msg_put_u64(b, f->own_hi[k][a]);
            }
    }
    return finish(b);
}

int msg_unpack_frame(msg_frame *f, vp_params *out, const void *buf,
                     size_t len, char *err, size_t errlen)
{
    vp_params p = *out;
    const vp_setting *set;
    char why[256];
    msg_rd r;
    size_t n, i;

    msg_rd_init(&r, buf, len);
    if (msg_get_header(&r, MSG_TAG_FRAME, err, errlen))
        return -1;
    f->frame = msg_get_i32(&r);
    f->what = msg_get_u32(&r);
    f->t_sent = msg_get_f64(&r);
    if (r.err)
        return check_end(&r, "frame", err, errlen);
    if (f->frame < 1)
        return bad_int(err, errlen, "frame", "frame", f->frame, 1,
                       2147483647L);
    if (f->what & ~(unsigned)(MSG_FR_VIEW | MSG_FR_TF | MSG_FR_CALIBRATE
                              | MSG_FR_OWN | MSG_FR_RGB8 | MSG_FR_RGBA8))
        return bad_int(err, errlen, "frame", "what", (long)f->what, 0, 63);
    if ((f->what & MSG_FR_RGB8) && (f->what & MSG_FR_RGBA8)) {
        snprintf(err, errlen, "frame message: field 'what' = %u asks for "
                 "8-bit RGB and RGBA at once (expected at most one)",
                 f->what);
        return -1;
    }
    set = vp_settings(&n);
    for (i = 0; i < n && !r.err; i++)
        if ((set[i].part & part_of(f->what))
            && get_setting(&r, &set[i], &p, err, errlen))
            return -1;
    f->nown = 0;
    if (f->what & MSG_FR_OWN) {
        int k, a;
        f->nown = msg_get_i32(&r);
        if (!r.err && (f->nown < 1 || f->nown > MSG_MAX_PES))
            return bad_int(err, errlen, "frame", "nown", f->nown, 1,
                           MSG_MAX_PES);
        for (k = 0; k < f->nown && !r.err; k++)
            for (a = 0; a < 3; a++) {
                f->own_lo[k][a] = (size_t)msg_get_u64(&r);
                f->own_hi[k][a] = (size_t)msg_get_u64(&r);
                if (!r.err && (f->own_lo[k][a] >= f->own_hi[k][a]
                               || f->own_hi[k][a] > VP_MAX_DIM)) {
                    snprintf(err, errlen, "frame message: bad value for "
                             "'own' of pe %d along axis %d: [%zu,%zu) "
                             "(expected a non-empty box in 0..%d)", k, a,
                             f->own_lo[k][a], f->own_hi[k][a], VP_MAX_DIM);
                    return -1;
                }
            }
    }
    if (check_end(&r, "frame", err, errlen))
        return -1;
    /* the renderer's own check of the whole set (the settings table) */
    if (vp_params_check(&p, why, sizeof why) != 0) {
        snprintf(err, errlen, "frame message: %s", why);
        return -1;
    }
    *out = p;
    return 0;
}

/* ---- quit ---- */

int msg_pack_quit(msg_buf *b)
{
    msg_buf_reset(b);
    msg_put_header(b, MSG_TAG_QUIT);
    return finish(b);
}

int msg_unpack_quit(const void *buf, size_t len, char *err, size_t errlen)
{
    msg_rd r;

    msg_rd_init(&r, buf, len);
    if (msg_get_header(&r, MSG_TAG_QUIT, err, errlen))
        return -1;
    return check_end(&r, "quit", err, errlen);
}

/* ---- timing (shared by piece and image) ---- */

static void put_timing(msg_buf *b, const msg_timing *t)
{
    msg_put_f64(b, t->setup_ms);
    msg_put_f64(b, t->render_ms);
    msg_put_f64(b, t->composite_ms);
    msg_put_f64(b, t->collect_ms);
    msg_put_u64(b, t->composite_bytes);
    msg_put_u64(b, t->collect_bytes);
    msg_put_f64(b, t->classify_ms);
    msg_put_f64(b, t->shade_ms);
    msg_put_f64(b, t->vp_composite_ms);
    msg_put_f64(b, t->warp_ms);
    msg_put_u64(b, t->classified_bytes);
    msg_put_u64(b, t->nonempty_voxels);
    msg_put_f64(b, t->bytes_per_voxel);
    msg_put_u32(b, t->rebuilt);
    msg_put_u32(b, t->effects);
    msg_put_f64(b, t->balance_ms);
}

static void get_timing(msg_rd *r, msg_timing *t)
{
    t->setup_ms = msg_get_f64(r);
    t->render_ms = msg_get_f64(r);
    t->composite_ms = msg_get_f64(r);
    t->collect_ms = msg_get_f64(r);
    t->composite_bytes = msg_get_u64(r);
    t->collect_bytes = msg_get_u64(r);
    t->classify_ms = msg_get_f64(r);
    t->shade_ms = msg_get_f64(r);
    t->vp_composite_ms = msg_get_f64(r);
    t->warp_ms = msg_get_f64(r);
    t->classified_bytes = msg_get_u64(r);
    t->nonempty_voxels = msg_get_u64(r);
    t->bytes_per_voxel = msg_get_f64(r);
    t->rebuilt = msg_get_u32(r);
    t->effects = msg_get_u32(r);
    t->balance_ms = msg_get_f64(r);
}

/* ---- piece ---- */

/* A piece's message up to its payload. */
static void put_piece_head(msg_buf *b, const msg_piece *m)
{
    msg_buf_reset(b);
    msg_put_header(b, MSG_TAG_PIECE);
    msg_put_i32(b, m->frame);
    msg_put_i32(b, m->pe);
    msg_put_i32(b, m->x0);
    msg_put_i32(b, m->y0);
    msg_put_i32(b, m->x1);
    msg_put_i32(b, m->y1);
    msg_put_i32(b, m->zlib);
    msg_put_u64(b, m->raw_len);
    msg_put_u64(b, m->data_len);
    put_timing(b, &m->t);
}

int msg_pack_piece(msg_buf *b, const msg_piece *m, const void *data,
                   size_t row_bytes, size_t stride)
{
    const unsigned char *src = data;
    unsigned char *q;
    size_t left = (size_t)m->data_len;

    put_piece_head(b, m);
    q = msg_put_space(b, left);
    for (; q && left > 0 && row_bytes > 0; src += stride) {
        size_t n = left < row_bytes ? left : row_bytes;
        memcpy(q, src, n);
        q += n;
        left -= n;
    }
    return finish(b);
}

size_t msg_piece_size(const msg_piece *m)
{
    msg_buf b;
    size_t n;

    msg_buf_init(&b);
    put_piece_head(&b, m);
    n = b.err ? 0 : b.len + (size_t)m->data_len;
    msg_buf_free(&b);
    return n;
}

int msg_unpack_piece(msg_piece *m, const void *buf, size_t len, char *err,
                     size_t errlen)
{
    msg_rd r;
    uint64_t want;

    memset(m, 0, sizeof *m);
    msg_rd_init(&r, buf, len);
    if (msg_get_header(&r, MSG_TAG_PIECE, err, errlen))
        return -1;
    m->frame = msg_get_i32(&r);
    m->pe = msg_get_i32(&r);
    m->x0 = msg_get_i32(&r);
    m->y0 = msg_get_i32(&r);
    m->x1 = msg_get_i32(&r);
    m->y1 = msg_get_i32(&r);
    m->zlib = msg_get_i32(&r);
    m->raw_len = msg_get_u64(&r);
    m->data_len = msg_get_u64(&r);
    get_timing(&r, &m->t);
    if (r.err)
        return check_end(&r, "piece", err, errlen);
    if (m->pe < 0 || m->pe >= MSG_MAX_PES)
        return bad_int(err, errlen, "piece", "pe", m->pe, 0,
                       MSG_MAX_PES - 1);
    if (m->x0 < 0 || m->y0 < 0 || m->x1 < m->x0 || m->y1 < m->y0
        || m->x1 > 65536 || m->y1 > 65536) {
        snprintf(err, errlen, "piece message: bad rect [%d,%d)x[%d,%d) "
                 "(expected 0 <= x0 <= x1 <= 65536, same for y)", m->x0,
                 m->x1, m->y0, m->y1);
        return -1;
    }
    want = (uint64_t)(m->x1 - m->x0) * (uint64_t)(m->y1 - m->y0) * 16u;
    if (m->raw_len != want) {
        snprintf(err, errlen, "piece message: raw length %llu for rect "
                 "%dx%d (expected %llu)", (unsigned long long)m->raw_len,
                 m->x1 - m->x0, m->y1 - m->y0, (unsigned long long)want);
        return -1;
    }
    if (m->zlib != 0 && m->zlib != 1)
        return bad_int(err, errlen, "piece", "zlib", m->zlib, 0, 1);
    if (!m->zlib && m->data_len != m->raw_len) {
        snprintf(err, errlen, "piece message: data length %llu (expected "
                 "%llu for uncompressed)", (unsigned long long)m->data_len,
                 (unsigned long long)m->raw_len);
        return -1;
    }
    m->data = msg_get_span(&r, (size_t)m->data_len);
    return check_end(&r, "piece", err, errlen);
}

/* ---- image ---- */

/* Bytes a pixel of an image format takes (0: not a format). */
static size_t image_pixel_bytes(int format)
{
    return format == MSG_IMG_FLOAT ? 16 : format == MSG_IMG_RGB8 ? 3
        : format == MSG_IMG_RGBA8 ? 4 : 0;
}

/* Everything of an image message before its pixels. */
static void put_image_head(msg_buf *b, const msg_image *m)
{
    int i;

    msg_put_header(b, MSG_TAG_IMAGE);
    msg_put_i32(b, m->frame);
    msg_put_i32(b, m->width);
    msg_put_i32(b, m->height);
    put_timing(b, &m->tmax);
    put_timing(b, &m->t0);
    msg_put_f64(b, m->imbalance);
    msg_put_i32(b, m->npes);
    for (i = 0; i < m->npes && i < MSG_MAX_PES; i++)
        msg_put_f64(b, m->pe_ms[i]);
    msg_put_f64(b, m->serial_ms);
    msg_put_i32(b, m->format);
}

int msg_pack_image(msg_buf *b, const msg_image *m, const void *pixels)
{
    size_t npix = (size_t)m->width * (size_t)m->height;

    msg_buf_reset(b);
    put_image_head(b, m);
    if (m->format == MSG_IMG_FLOAT)
        msg_put_floats(b, pixels, npix * 4);
    else
        msg_put_bytes(b, pixels, npix * image_pixel_bytes(m->format));
    return finish(b);
}

size_t msg_image_size(const msg_image *m)
{
    size_t npix = (size_t)m->width * (size_t)m->height, n;
    msg_buf b;

    msg_buf_init(&b);
    put_image_head(&b, m);
    n = b.err ? 0 : b.len + npix * image_pixel_bytes(m->format);
    msg_buf_free(&b);
    return n;
}

int msg_unpack_image(msg_image *m, const void *buf, size_t len, char *err,
                     size_t errlen)
{
    msg_rd r;
    size_t n;
    const unsigned char *px;
    int i;

    memset(m, 0, sizeof *m);
    msg_rd_init(&r, buf, len);
    if (msg_get_header(&r, MSG_TAG_IMAGE, err, errlen))
        return -1;
    m->frame = msg_get_i32(&r);
    m->width = msg_get_i32(&r);
    m->height = msg_get_i32(&r);
    get_timing(&r, &m->tmax);
    get_timing(&r, &m->t0);
    m->imbalance = msg_get_f64(&r);
    m->npes = msg_get_i32(&r);
    if (r.err)
        return check_end(&r, "image", err, errlen);
    if (m->npes < 1 || m->npes > MSG_MAX_PES)
        return bad_int(err, errlen, "image", "npes", m->npes, 1,
                       MSG_MAX_PES);
    for (i = 0; i < m->npes; i++)
        m->pe_ms[i] = msg_get_f64(&r);
    m->serial_ms = msg_get_f64(&r);
    if (r.err)
        return check_end(&r, "image", err, errlen);
    if (!(m->serial_ms >= 0 && m->serial_ms < 1e9)) {
        snprintf(err, errlen, "image message: bad value for 'serial_ms': "
                 "%g (expected 0..1e9 ms)", m->serial_ms);
        return -1;
    }
    if (m->width < 1 || m->width > 8192)
        return bad_int(err, errlen, "image", "width", m->width, 1, 8192);
    if (m->height < 1 || m->height > 8192)
        return bad_int(err, errlen, "image", "height", m->height, 1, 8192);
    m->format = msg_get_i32(&r);
    if (r.err)
        return check_end(&r, "image", err, errlen);
    if (image_pixel_bytes(m->format) == 0)
        return bad_int(err, errlen, "image", "format", m->format,
                       MSG_IMG_FLOAT, MSG_IMG_RGBA8);
    n = (size_t)m->width * (size_t)m->height
        * image_pixel_bytes(m->format);
    px = msg_get_span(&r, n);
    if (check_end(&r, "image", err, errlen))
        return -1;
    if (m->format != MSG_IMG_FLOAT) {
        m->pix8 = px;
        return 0;
    }
    m->rgba = (const float *)px;
    if (((uintptr_t)m->rgba & 3u) != 0) {
        snprintf(err, errlen, "image message: pixel data not aligned");
        return -1;
    }
    return 0;
}

/* ---- error ---- */

int msg_pack_error(msg_buf *b, const msg_error *m)
{
    msg_buf_reset(b);
    msg_put_header(b, MSG_TAG_ERROR);
    msg_put_i32(b, m->pe);
    msg_put_i32(b, m->code);
    msg_put_str(b, m->text);
    return finish(b);
}

int msg_unpack_error(msg_error *m, const void *buf, size_t len, char *err,
                     size_t errlen)
{
    msg_rd r;

    memset(m, 0, sizeof *m);
    msg_rd_init(&r, buf, len);
    if (msg_get_header(&r, MSG_TAG_ERROR, err, errlen))
        return -1;
    m->pe = msg_get_i32(&r);
    m->code = msg_get_i32(&r);
    msg_get_str(&r, m->text, sizeof m->text);
    return check_end(&r, "error", err, errlen);
}
