/*
 * msg.h: message tags, the protocol version, and serialisation of every
 * message between the master and the slaves (PEs) to and from byte
 * buffers.  The encoding is explicit little-endian, so it does not
 * depend on the transport's packing.  Every unpack checks the magic,
 * the version, the kind, the length and the ranges of what it reads, and
 * names the field and the expected range when it rejects a message.
 *
 * Who calls it: master/, slave/, common/bswap.c, common/collect.c and
 * tests/unit/test_msg.c.  Library code: never prints or exits.
 */
#ifndef MSG_H
#define MSG_H

#include <stddef.h>
#include <stdint.h>
#include "vp.h"

#define MSG_MAGIC 0x534d5056u   /* "VPMS" little-endian */
#define MSG_VERSION 1u
#define MSG_MAX_PES 256         /* largest P the messages can describe */
#define MSG_COOKIE_LEN 16       /* doorbell cookie bytes */

/* Tags (also the "kind" field inside each message). */
enum {
    MSG_TAG_NONE = 0,
    MSG_TAG_EXIT = 1,       /* PvmTaskExit notification (from pvmd) */
    MSG_TAG_INIT = 2,       /* master -> each PE: ranks, tids, options */
    MSG_TAG_BELL = 3,       /* PE 0 -> master: doorbell port */
    MSG_TAG_VOLUME = 4,     /* master -> PE 0 -> tree: file + bricks */
    MSG_TAG_FRAME = 5,      /* master -> PE 0 -> tree: what changed */
    MSG_TAG_QUIT = 6,       /* master -> PE 0 -> tree */
    MSG_TAG_PIECE = 7,      /* PE -> PE 0: compressed final piece */
    MSG_TAG_IMAGE = 8,      /* PE 0 -> master: warped image + timing */
    MSG_TAG_ERROR = 9,      /* PE -> master: pe, code, text */
    MSG_TAG_FOLD = 10,      /* binary-swap: extra PE folds into partner */
    MSG_TAG_SWAP = 11,      /* binary-swap rounds use SWAP + round */
    MSG_TAG_COUNT = 40
};

enum {                      /* msg_init.flags */
    MSG_F_ZLIB = 1u << 0,   /* compress collect pieces from other hosts */
    MSG_F_DIRECT = 1u << 1, /* PvmRouteDirect between tasks */
    MSG_F_STATS = 1u << 2,  /* send renderer statistics */
    MSG_F_ZLIB_LOCAL = 1u << 3, /* compress on PE 0's host as well */
    MSG_F_SHM = 1u << 4,    /* big payloads through shared memory between
                               tasks of one host (common/comm_shm.h) */
    MSG_F_ALL = (1u << 5) - 1   /* every flag above */
};

enum {                      /* msg_frame.what: the settings of the
                               renderer's table (vp.h) in one part */
    MSG_FR_VIEW = 1u << 0,  /* VP_PART_VIEW: view, zoom, shift, image size,
                               background */
    MSG_FR_TF = 1u << 1,    /* VP_PART_TF: classification, shading,
                               quality, mode */
    MSG_FR_CALIBRATE = 1u << 2, /* a measuring frame for the k-d split
                                   (its image is not kept): classify only
                                   the view's principal axis, since the
                                   bricks may be re-split after it */
    MSG_FR_OWN = 1u << 3,       /* the box each PE composites from this
                                   frame on, inside the brick it holds
                                   (the k-d cuts moved, kd_move_cuts) */
    MSG_FR_RGB8 = 1u << 4,  /* send the image as 8-bit RGB over the
                               background (what the PNG holds) */
    MSG_FR_RGBA8 = 1u << 5  /* send it as 8-bit RGBA, not premultiplied
                               (--alpha); neither bit: premultiplied
                               float RGBA */
};

enum {                      /* msg_image.format: how the pixels travel */
    MSG_IMG_FLOAT = 0,      /* premultiplied float RGBA, 16 bytes */
    MSG_IMG_RGB8 = 1,       /* 8-bit RGB over the background, 3 bytes */
    MSG_IMG_RGBA8 = 2       /* 8-bit RGBA, not premultiplied, 4 bytes */
};

/* ---- growable writer and bounded reader ---- */
typedef struct msg_buf {
    unsigned char *p;       /* owned, or borrowed when fixed */
    size_t len;             /* bytes written */
    size_t cap;
    int err;                /* sticky: 1 after an allocation failure
                               (fixed: after writing past cap) */
    int fixed;              /* 1: p is borrowed storage of cap bytes
                               (msg_buf_into), never grown or freed */
} msg_buf;

void msg_buf_init(msg_buf *b);
void msg_buf_free(msg_buf *b);              /* keeps b reusable */
void msg_buf_reset(msg_buf *b);             /* len = 0, keeps memory */
/* The writer to build a message in: tmp over the cap bytes at space
 * (borrowed, e.g. comm_send_space's) when space is not NULL, else own,
 * reset.  Either way it starts empty. */
msg_buf *msg_buf_into(msg_buf *tmp, void *space, size_t cap, msg_buf *own);
void msg_put_u32(msg_buf *b, uint32_t v);
void msg_put_i32(msg_buf *b, int32_t v);
void msg_put_u64(msg_buf *b, uint64_t v);
void msg_put_f32(msg_buf *b, float v);
void msg_put_f64(msg_buf *b, double v);
void msg_put_bytes(msg_buf *b, const void *p, size_t n);
void msg_put_floats(msg_buf *b, const float *v, size_t n);
void msg_put_str(msg_buf *b, const char *s);
/* Reserve n bytes and return where they go (NULL on no memory). */
unsigned char *msg_put_space(msg_buf *b, size_t n);
/* Write the common header: magic, version, kind. */
void msg_put_header(msg_buf *b, int kind);

typedef struct msg_rd {
    const unsigned char *p; /* borrowed */
    size_t len;
    size_t pos;
    int err;                /* sticky: 1 after reading past the end */
} msg_rd;

void msg_rd_init(msg_rd *r, const void *p, size_t len);
uint32_t msg_get_u32(msg_rd *r);
int32_t msg_get_i32(msg_rd *r);
uint64_t msg_get_u64(msg_rd *r);
float msg_get_f32(msg_rd *r);
double msg_get_f64(msg_rd *r);
void msg_get_bytes(msg_rd *r, void *out, size_t n);
void msg_get_floats(msg_rd *r, float *out, size_t n);
/* Pointer to the next n bytes (NULL, err set, if fewer remain). */
const unsigned char *msg_get_span(msg_rd *r, size_t n);
/* Reads a string into out (at most cap-1 chars); err if too long. */
void msg_get_str(msg_rd *r, char *out, size_t cap);
/* Check magic, version and kind; 0 or -1 with err filled. */
int msg_get_header(msg_rd *r, int kind, char *err, size_t errlen);

/* Name of a tag for messages ("frame"), "?" if unknown. */
const char *msg_tag_name(int tag);

/* ---- the messages ---- */

/* master -> every PE, once. */
typedef struct msg_init {
    int rank;                   /* 0..size-1 */
    int size;                   /* 1..MSG_MAX_PES */
    int master_tid;
    int tids[MSG_MAX_PES];      /* tids of ranks 0..size-1 */
    unsigned flags;             /* MSG_F_* */
    int frag_size;              /* PvmFragSize to use, 0 = default */
    int delay_ms;               /* test hook: sleep this long in render */
    unsigned char cookie[MSG_COOKIE_LEN]; /* doorbell cookie (PE 0) */
} msg_init;

/* The volume: where the voxels are and who owns which brick. */
typedef struct msg_volume {
    vp_volfile vf;              /* file description (never voxels) */
    int nbricks;                /* == number of PEs */
    size_t lo[MSG_MAX_PES][3];  /* brick of PE i, [lo, hi) */
    size_t hi[MSG_MAX_PES][3];
    int ghost;                  /* ghost border in voxels, >= 1 */
} msg_volume;

/* One frame: header plus the sections named in 'what'.  Unpacking
 * applies the sections onto *p, leaving the others unchanged. */
typedef struct msg_frame {
    int frame;                  /* 1-based frame number */
    unsigned what;              /* MSG_FR_* present */
    double t_sent;              /* master's CLOCK_REALTIME at send, s */
    int nown;                   /* MSG_FR_OWN: boxes, one per PE */
    size_t own_lo[MSG_MAX_PES][3];  /* PE i composites [own_lo, own_hi) */
    size_t own_hi[MSG_MAX_PES][3];
} msg_frame;

/* Timing of one PE for one frame (ms) and bytes it sent. */
typedef struct msg_timing {
    double setup_ms;            /* frame message received -> render */
    double render_ms;           /* vp_render_interm */
    double composite_ms;        /* binary-swap */
    double collect_ms;          /* compress + send (PE 0: + assemble, warp) */
    uint64_t composite_bytes;   /* bytes sent during binary-swap */
    uint64_t collect_bytes;     /* bytes sent during collect */
    /* renderer statistics of this PE's last render */
    double classify_ms, shade_ms, vp_composite_ms, warp_ms;
    uint64_t classified_bytes;
    uint64_t nonempty_voxels;
    double bytes_per_voxel;
    unsigned rebuilt, effects;
    double balance_ms;          /* the time the k-d split balances on:
                                   the render's thread CPU time, in a
                                   measuring frame of the view rendered
                                   again (classification done), else
                                   less the classification */
} msg_timing;

/* PE -> PE 0 after binary-swap: the non-empty part of its final piece.
 * Pixels are float RGBA premultiplied, row by row over the data rect,
 * raw or zlib-compressed. */
typedef struct msg_piece {
    int frame;
    int pe;
    int x0, y0, x1, y1;         /* data rect in the intermediate image */
    int zlib;                   /* 1: data is zlib-compressed */
    uint64_t raw_len;           /* bytes before compression */
    uint64_t data_len;          /* bytes that follow */
    msg_timing t;
    const unsigned char *data;  /* borrowed: points into the message */
} msg_piece;

/* PE 0 -> master: the finished image and the frame's timing. */
typedef struct msg_image {
    int frame;
    int width, height;          /* final image, 1..8192 */
    msg_timing tmax;            /* max over PEs (bytes: sums over PEs) */
    msg_timing t0;              /* PE 0's own values (stats) */
    double imbalance;           /* max/mean non-empty voxels, >= 1 */
    int npes;                   /* entries of pe_ms, 1..MSG_MAX_PES */
    double pe_ms[MSG_MAX_PES];  /* each PE's balance_ms */
    double serial_ms;           /* PE 0's thread CPU ms for its work that
                                   the others do not wait for, last
                                   measured (the frame before's warp,
                                   8-bit conversion, pack and send of
                                   the image), >= 0 */
    int format;                 /* MSG_IMG_*: which pointer is set */
    const float *rgba;          /* borrowed: width*height*4 floats, or
                                 * NULL */
    const unsigned char *pix8;  /* borrowed: width*height*3 or *4 bytes
                                 * (RGB8, RGBA8), or NULL */
} msg_image;

typedef struct msg_error {
    int pe;
    int code;
    char text[512];
} msg_error;

/* Each pack function resets b and writes one whole message; returns 0 or
 * -1 on no memory.  Each unpack returns 0 or -1 with err naming the
 * message, the field, the value and the expected range. */
int msg_pack_init(msg_buf *b, const msg_init *m);
int msg_unpack_init(msg_init *m, const void *buf, size_t len, char *err,
                    size_t errlen);
int msg_pack_bell(msg_buf *b, int port, const char *host);
int msg_unpack_bell(int *port, char *host, size_t hostcap, const void *buf,
                    size_t len, char *err, size_t errlen);
int msg_pack_volume(msg_buf *b, const msg_volume *m);
int msg_unpack_volume(msg_volume *m, const void *buf, size_t len,
                      char *err, size_t errlen);
int msg_pack_frame(msg_buf *b, const msg_frame *f, const vp_params *p);
int msg_unpack_frame(msg_frame *f, vp_params *p, const void *buf,
                     size_t len, char *err, size_t errlen);
int msg_pack_quit(msg_buf *b);
int msg_unpack_quit(const void *buf, size_t len, char *err, size_t errlen);
/* The payload (m->data_len bytes) is appended after the header, read as
 * rows of row_bytes bytes, each stride bytes after the one before (a
 * block in one piece: row_bytes = stride = data_len), so that a rect of
 * an image is packed straight from the image. */
int msg_pack_piece(msg_buf *b, const msg_piece *m, const void *data,
                   size_t row_bytes, size_t stride);
/* The length msg_pack_piece gives m's message (0 on no memory). */
size_t msg_piece_size(const msg_piece *m);
int msg_unpack_piece(msg_piece *m, const void *buf, size_t len, char *err,
                     size_t errlen);
/* pixels: width*height*4 floats or *3 or *4 bytes, as m->format says */
int msg_pack_image(msg_buf *b, const msg_image *m, const void *pixels);
/* The length msg_pack_image gives m (0 on no memory). */
size_t msg_image_size(const msg_image *m);
int msg_unpack_image(msg_image *m, const void *buf, size_t len, char *err,
                     size_t errlen);
int msg_pack_error(msg_buf *b, const msg_error *m);
int msg_unpack_error(msg_error *m, const void *buf, size_t len, char *err,
                     size_t errlen);

#endif
