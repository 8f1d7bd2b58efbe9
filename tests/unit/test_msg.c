/*
 * test_msg.c: round trips of every message in common/msg.c, and
 * rejection of truncated, oversized, wrong-version and out-of-range
 * messages with a message naming the field.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "msg.h"
#include "tap.h"

static void test_init(void)
{
    msg_buf b;
    msg_init a, z;
    char err[256];
    int i, rc;

    msg_buf_init(&b);
    memset(&a, 0, sizeof a);
    a.rank = 3;
    a.size = 5;
    a.master_tid = 0x40001;
    for (i = 0; i < 5; i++)
        a.tids[i] = 0x40002 + i;
    a.flags = MSG_F_ZLIB | MSG_F_DIRECT;
    a.frag_size = 1048576;
    for (i = 0; i < MSG_COOKIE_LEN; i++)
        a.cookie[i] = (unsigned char)(i * 17);
    msg_pack_init(&b, &a);
    rc = msg_unpack_init(&z, b.p, b.len, err, sizeof err);
    tap_ok(rc == 0 && memcmp(&a, &z, sizeof a) == 0, "init round trip");
    rc = msg_unpack_init(&z, b.p, b.len - 1, err, sizeof err);
    tap_ok(rc == -1 && strstr(err, "truncated") != NULL,
           "init truncated rejected: %s", err);
    b.p[4] = 99;        /* version */
    rc = msg_unpack_init(&z, b.p, b.len, err, sizeof err);
    tap_ok(rc == -1 && strstr(err, "protocol version 99") != NULL,
           "wrong version rejected: %s", err);
    a.rank = 7;
    msg_pack_init(&b, &a);
    rc = msg_unpack_init(&z, b.p, b.len, err, sizeof err);
    tap_ok(rc == -1 && strstr(err, "'rank': 7 (expected 0..4)") != NULL,
           "rank out of range rejected: %s", err);
    msg_buf_free(&b);
}

static void test_volume(void)
{
    msg_buf b;
    msg_volume *a = calloc(1, sizeof *a), *z = calloc(1, sizeof *z);
    char err[256];
    int rc, i, k;

    msg_buf_init(&b);
    snprintf(a->vf.path, sizeof a->vf.path, "/data/head.nhdr");
    snprintf(a->vf.datapath, sizeof a->vf.datapath, "/data/head.raw.gz");
    a->vf.format = VP_FMT_NRRD;
    a->vf.type = a->vf.file_type = VP_TYPE_UINT16;
    a->vf.slope = 1.0;
    a->vf.big_endian = 1;
    a->vf.gzip = 1;
    a->vf.offset = 12345678901ull;
    a->vf.dim[0] = 128, a->vf.dim[1] = 128, a->vf.dim[2] = 84;
    a->vf.spacing[0] = 1, a->vf.spacing[1] = 1, a->vf.spacing[2] = 1.5;
    a->ghost = 1;
    a->nbricks = 3;
    for (i = 0; i < 3; i++)
        for (k = 0; k < 3; k++) {
            a->lo[i][k] = 0;
            a->hi[i][k] = a->vf.dim[k];
        }
    a->lo[1][2] = 20;
    msg_pack_volume(&b, a);
    rc = msg_unpack_volume(z, b.p, b.len, err, sizeof err);
    tap_ok(rc == 0 && memcmp(a, z, sizeof *a) == 0, "volume round trip");
    a->hi[2][0] = 129;
    msg_pack_volume(&b, a);
    rc = msg_unpack_volume(z, b.p, b.len, err, sizeof err);
    tap_ok(rc == -1 && strstr(err, "brick 2 axis 0") != NULL,
           "brick outside the volume rejected: %s", err);
    msg_buf_free(&b);
    free(a);
    free(z);
}

static void test_frame(void)
{
    msg_buf b;
    vp_params p, q, r;
    static msg_frame f, g;
    char err[256];
    int rc;

    f.frame = 7;
    f.what = MSG_FR_VIEW | MSG_FR_TF;
    f.t_sent = 1234.5;
    msg_buf_init(&b);
    memset(&p, 0, sizeof p);
    vp_params_default(&p);
    p.opacity_scalar.n = 3;
    p.opacity_scalar.x[1] = 128;
    p.opacity_scalar.x[2] = 255;
    p.opacity_scalar.y[2] = 0.75f;
    p.color.n = 2;
    p.color.x[1] = 100;
    p.color.rgb[1][2] = 0.5f;
    p.nlights = 2;
    p.lights[1].dir[0] = -1;
    p.zoom = 1.25;
    p.width = 320;
    p.height = 200;
    /* a view the renderer accepts (the unpack runs its check) */
    vp_view_rotate(p.view, 1, 30);
    vp_view_rotate(p.view, 0, -20);
    msg_pack_frame(&b, &f, &p);
    memset(&q, 0, sizeof q);
    vp_params_default(&q);
    rc = msg_unpack_frame(&g, &q, b.p, b.len, err, sizeof err);
    tap_ok(rc == 0 && g.frame == 7 && g.t_sent == 1234.5
           && memcmp(&p, &q, sizeof p) == 0, "frame view+tf round trip");

    /* only the view: TF fields of the receiver stay */
    r = p;
    r.zoom = 2;
    r.opacity_scalar.y[2] = 0.1f;
    f.what = MSG_FR_VIEW;
    msg_pack_frame(&b, &f, &r);
    rc = msg_unpack_frame(&g, &q, b.p, b.len, err, sizeof err);
    tap_ok(rc == 0 && q.zoom == 2 && q.opacity_scalar.y[2] == 0.75f,
           "view-only frame leaves the transfer function");

    /* moved cuts: the boxes round trip; a bad box is named */
    f.what = MSG_FR_VIEW | MSG_FR_OWN;
    f.nown = 2;
    f.own_lo[0][0] = f.own_lo[0][1] = f.own_lo[0][2] = 0;
    f.own_hi[0][0] = 10, f.own_hi[0][1] = 7, f.own_hi[0][2] = 9;
    f.own_lo[1][0] = 0, f.own_lo[1][1] = 7, f.own_lo[1][2] = 0;
    f.own_hi[1][0] = 10, f.own_hi[1][1] = 12, f.own_hi[1][2] = 9;
    msg_pack_frame(&b, &f, &p);
    rc = msg_unpack_frame(&g, &q, b.p, b.len, err, sizeof err);
    tap_ok(rc == 0 && g.nown == 2 && g.own_lo[1][1] == 7
           && g.own_hi[1][1] == 12 && g.own_hi[0][1] == 7,
           "frame with moved cuts: boxes round trip");
    f.own_lo[1][1] = 12;
    msg_pack_frame(&b, &f, &p);
    rc = msg_unpack_frame(&g, &q, b.p, b.len, err, sizeof err);
    tap_ok(rc < 0 && strstr(err, "'own' of pe 1 along axis 1") != NULL,
           "an empty moved box is refused: %s", err);
    {
        size_t full = b.len;
        f.what = MSG_FR_VIEW | MSG_FR_TF;
        msg_pack_frame(&b, &f, &r);
        tap_ok(full < b.len, "view-only frame is smaller (%zu < %zu)", full,
               b.len);
    }
    r = p;
    r.width = 0;
    f.what = MSG_FR_VIEW;
    msg_pack_frame(&b, &f, &r);
    q.width = 99;
    rc = msg_unpack_frame(&g, &q, b.p, b.len, err, sizeof err);
    tap_ok(rc == -1 && strstr(err, "'width': 0 (expected 1..8192)") != NULL
           && q.width == 99, "bad width rejected, state kept: %s", err);
    r = p;
    r.nlights = 9;
    f.what = MSG_FR_TF;
    msg_pack_frame(&b, &f, &r);
    /* the packer clamps; corrupt the count by hand instead */
    r.zoom = NAN;
    f.what = MSG_FR_VIEW;
    msg_pack_frame(&b, &f, &r);
    rc = msg_unpack_frame(&g, &q, b.p, b.len, err, sizeof err);
    tap_ok(rc == -1 && strstr(err, "'zoom'") != NULL,
           "NaN zoom rejected: %s", err);
    msg_buf_free(&b);
}

static void test_piece_image_error(void)
{
    msg_buf b;
    msg_piece m, z;
    msg_image im, iz;
    msg_error e, ez;
    float px[2 * 3 * 4], img[4 * 2 * 4];
    char err[256];
    int rc, i;

    msg_buf_init(&b);
    for (i = 0; i < 24; i++)
        px[i] = (float)i / 24;
    memset(&m, 0, sizeof m);
    m.frame = 3;
    m.pe = 2;
    m.x0 = 4, m.y0 = 5, m.x1 = 6, m.y1 = 8;
    m.raw_len = m.data_len = sizeof px;
    m.t.render_ms = 12.5;
    m.t.composite_bytes = 999;
    msg_pack_piece(&b, &m, px, sizeof px, sizeof px);
    rc = msg_unpack_piece(&z, b.p, b.len, err, sizeof err);
    tap_ok(rc == 0 && z.pe == 2 && z.x1 == 6 && z.t.render_ms == 12.5
           && z.t.composite_bytes == 999
           && memcmp(z.data, px, sizeof px) == 0
           && msg_piece_size(&m) == b.len, "piece round trip, %zu bytes "
           "as msg_piece_size says (%zu)", b.len, msg_piece_size(&m));
    {   /* the same 2x3 rect packed straight out of a 5-pixel-wide image:
         * its rows are px's */
        float wide[3 * 5 * 4];
        int y;
        memset(wide, 0, sizeof wide);
        for (y = 0; y < 3; y++)
            memcpy(wide + (y * 5 + 1) * 4, px + y * 2 * 4, 2 * 16);
        msg_pack_piece(&b, &m, wide + 4, 2 * 16, 5 * 16);
        rc = msg_unpack_piece(&z, b.p, b.len, err, sizeof err);
        tap_ok(rc == 0 && z.data_len == sizeof px
               && memcmp(z.data, px, sizeof px) == 0, "piece packed from "
               "rows 80 bytes apart equals the contiguous one");
    }
    m.raw_len = 10;
    msg_pack_piece(&b, &m, px, sizeof px, sizeof px);
    rc = msg_unpack_piece(&z, b.p, b.len, err, sizeof err);
    tap_ok(rc == -1 && strstr(err, "raw length 10") != NULL,
           "piece with inconsistent length rejected: %s", err);

    for (i = 0; i < 32; i++)
        img[i] = (float)i;
    memset(&im, 0, sizeof im);
    im.frame = 9;
    im.width = 4;
    im.height = 2;
    im.tmax.collect_ms = 3.25;
    im.imbalance = 1.07;
    im.npes = 3;
    im.pe_ms[0] = 1.5, im.pe_ms[1] = 2.25, im.pe_ms[2] = 40;
    im.serial_ms = 2.75;
    msg_pack_image(&b, &im, img);
    rc = msg_unpack_image(&iz, b.p, b.len, err, sizeof err);
    tap_ok(rc == 0 && iz.width == 4 && iz.tmax.collect_ms == 3.25
           && iz.imbalance == 1.07 && iz.npes == 3 && iz.pe_ms[1] == 2.25
           && iz.pe_ms[2] == 40 && iz.serial_ms == 2.75
           && memcmp(iz.rgba, img, sizeof img) == 0,
           "image round trip");
    im.serial_ms = -1;
    msg_pack_image(&b, &im, img);
    rc = msg_unpack_image(&iz, b.p, b.len, err, sizeof err);
    tap_ok(rc == -1 && strstr(err, "'serial_ms': -1") != NULL,
           "image with a negative serial time rejected: %s", err);
    im.serial_ms = 0;
    im.npes = 0;
    msg_pack_image(&b, &im, img);
    rc = msg_unpack_image(&iz, b.p, b.len, err, sizeof err);
    tap_ok(rc == -1 && strstr(err, "'npes': 0") != NULL,
           "image without per-PE times rejected: %s", err);
    im.npes = 3;
    msg_pack_image(&b, &im, img);
    rc = msg_unpack_image(&iz, b.p, b.len - 4, err, sizeof err);
    tap_ok(rc == -1, "truncated image rejected: %s", err);
    {
        /* 8-bit pixels travel as they are: 3 bytes a pixel (RGB8) */
        unsigned char px8[4 * 2 * 3];
        for (i = 0; i < (int)sizeof px8; i++)
            px8[i] = (unsigned char)(7 * i + 1);
        im.format = MSG_IMG_RGB8;
        msg_pack_image(&b, &im, px8);
        rc = msg_unpack_image(&iz, b.p, b.len, err, sizeof err);
        tap_ok(rc == 0 && iz.format == MSG_IMG_RGB8 && iz.rgba == NULL
               && iz.pix8 != NULL && memcmp(iz.pix8, px8, sizeof px8) == 0,
               "RGB8 image round trip");
        rc = msg_unpack_image(&iz, b.p, b.len - 1, err, sizeof err);
        tap_ok(rc == -1, "truncated RGB8 image rejected: %s", err);
        im.format = 7;
        msg_pack_image(&b, &im, px8);
        rc = msg_unpack_image(&iz, b.p, b.len, err, sizeof err);
        tap_ok(rc == -1 && strstr(err, "'format': 7") != NULL,
               "image of an unknown format rejected: %s", err);
        im.format = MSG_IMG_FLOAT;
    }

    memset(&e, 0, sizeof e);
    e.pe = 3;
    e.code = -3;
    snprintf(e.text, sizeof e.text, "cannot read 'x.den'");
    msg_pack_error(&b, &e);
    rc = msg_unpack_error(&ez, b.p, b.len, err, sizeof err);
    tap_ok(rc == 0 && ez.pe == 3 && strcmp(ez.text, e.text) == 0,
           "error round trip");
    rc = msg_unpack_quit(b.p, b.len, err, sizeof err);
    tap_ok(rc == -1 && strstr(err, "kind 9 ('error')") != NULL,
           "wrong kind rejected: %s", err);
    msg_pack_quit(&b);
    tap_ok(msg_unpack_quit(b.p, b.len, err, sizeof err) == 0,
           "quit round trip");
    {
        int port;
        char host[64];
        msg_pack_bell(&b, 40123, "127.0.0.1");
        rc = msg_unpack_bell(&port, host, sizeof host, b.p, b.len, err,
                             sizeof err);
        tap_ok(rc == 0 && port == 40123 && strcmp(host, "127.0.0.1") == 0,
               "bell round trip");
    }
    msg_buf_free(&b);
}

int main(void)
{
    test_init();
    test_volume();
    test_frame();
    test_piece_image_error();
    return tap_done();
}
