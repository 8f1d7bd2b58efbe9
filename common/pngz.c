/*
 * pngz.c: a deflate encoder for the filtered rows of rendered frames
 * (see pngz.h).  The stream: a zlib header, blocks of at most
 * PNGZ_TOKENS tokens (literals and matches), each written with dynamic
 * Huffman codes (RFC 1951 3.2.7) or stored (3.2.4) when that is
 * smaller, the Adler-32 of the input.
 */
#include "pngz.h"

#include <assert.h>
#include <libdeflate.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#define PNGZ_TOKENS 16384       /* tokens a block: 8K-64K measured within
                                   0.5 % of size on frames */
#define MIN_RUN 4               /* shortest match (4 bytes compared at
                                   once) */
#define MIN_UP 6                /* at the row distance, whose code carries
                                   9 or more extra bits */
#define MAX_MATCH 258
#define WINDOW 32768
#define NLIT 286                /* literal/length symbols */
#define NDIST 30
#define NCL 19                  /* code-length symbols */

/* A token: a literal byte (bit 31 clear), or a match: bit 31, the length
 * code index (0..28) in bits 0-4, the distance code in bits 5-9, the
 * length's extra bits in 10-14 and the distance's in 15-27. */
#define TOK_MATCH 0x80000000u

#define HASH_BITS 14            /* the table of 4-byte sequences: 11 to
                                   15 bits measured within 1 % of speed,
                                   6 % of size on frames */

struct pngz {
    uint32_t tok[PNGZ_TOKENS];
    uint32_t head[1 << HASH_BITS];  /* last position + 1 of a sequence */
    uint32_t lfreq[NLIT], dfreq[NDIST];
    uint8_t len_code[MAX_MATCH + 1];    /* length -> code index 0..28 */
};

/* RFC 1951 3.2.5: lengths and distances, base and extra bits */
static const uint16_t len_base[29] = {
    3, 4, 5, 6, 7, 8, 9, 10, 11, 13, 15, 17, 19, 23, 27, 31, 35, 43, 51, 59,
    67, 83, 99, 115, 131, 163, 195, 227, 258
};
static const uint8_t len_extra[29] = {
    0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2, 2, 3, 3, 3, 3, 4, 4, 4, 4,
    5, 5, 5, 5, 0
};
static const uint8_t dist_extra[NDIST] = {
    0, 0, 0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 5, 5, 6, 6, 7, 7, 8, 8, 9, 9, 10, 10,
    11, 11, 12, 12, 13, 13
};
/* the order the code-length code's lengths are sent in (3.2.7) */
static const uint8_t cl_order[NCL] = {
    16, 17, 18, 0, 8, 7, 9, 6, 10, 5, 11, 4, 12, 3, 13, 2, 14, 1, 15
};
static const uint8_t cl_extra[NCL] = {
    0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 2, 3, 7
};

pngz *pngz_new(void)
{
    pngz *z = malloc(sizeof *z);
    int c, l;

    if (z == NULL)
        return NULL;
    /* every page touched once here, not in the first frame (calloc
     * would map untouched zero pages) */
    memset(z, 0, sizeof *z);
    for (c = 0; c < 29; c++)
        for (l = len_base[c]; l < len_base[c] + (1 << len_extra[c])
             && l <= MAX_MATCH; l++)
            z->len_code[l] = (uint8_t)c;
    z->len_code[MAX_MATCH] = 28;        /* 258 has a code of its own */
    return z;
}

void pngz_free(pngz *z)
{
    free(z);
}

size_t pngz_bound(size_t n)
{
    /* no block larger than stored: 5 bytes and a partial byte for each
     * stored piece of at most 65535 bytes, a piece more than n / 65535
     * for each block (blocks hold PNGZ_TOKENS tokens of a byte or more,
     * so there are at most n / PNGZ_TOKENS + 1); the zlib header and
     * Adler-32 */
    return n + 6 * (n / 65535 + n / PNGZ_TOKENS + 2) + 16;
}

/* ---- the bit writer (least significant bit first, 3.1.1) ---- */

typedef struct {
    uint64_t buf;
    unsigned cnt;           /* bits in buf, < 32 between calls */
    unsigned char *p;
} bits;

static inline void put(bits *b, uint32_t v, unsigned n)
{
    b->buf |= (uint64_t)v << b->cnt;
    b->cnt += n;
    if (b->cnt >= 32) {
        b->p[0] = (unsigned char)b->buf;
        b->p[1] = (unsigned char)(b->buf >> 8);
        b->p[2] = (unsigned char)(b->buf >> 16);
        b->p[3] = (unsigned char)(b->buf >> 24);
        b->p += 4;
        b->buf >>= 32;
        b->cnt -= 32;
    }
}

/* Write out the whole bytes and the partial one, padded with zeros. */
static void put_align(bits *b)
{
    while (b->cnt > 0) {
        *b->p++ = (unsigned char)b->buf;
        b->buf >>= 8;
        b->cnt = b->cnt > 8 ? b->cnt - 8 : 0;
    }
    b->buf = 0;
}

/* ---- Huffman codes ---- */

struct leaf {
    uint32_t f;
    uint16_t s;
};

static int leaf_cmp(const void *a, const void *b)
{
    const struct leaf *x = a, *y = b;
    if (x->f != y->f)
        return x->f < y->f ? -1 : 1;
    return x->s < y->s ? -1 : x->s > y->s;
}

/* Code lengths (len[0..n)) of a Huffman code for freq with no code
 * longer than maxbits.  Two symbols at least get a code (the caller
 * gives n >= 2), so the code is complete: every code is a full binary
 * tree, which zlib's inflater insists on.  Too long a code is cured by
 * halving the frequencies (kept nonzero) and building again: with every
 * frequency 1 the tree is balanced, ceil(log2 n) <= maxbits for the
 * alphabets here. */
static void huff_lengths(uint8_t *len, const uint32_t *freq, int n,
                         int maxbits)
{
    struct leaf lv[NLIT];
    uint32_t w[2 * NLIT];
    uint16_t parent[2 * NLIT];
    uint16_t depth[2 * NLIT];
    int cnt = 0, s, i, j, k, maxd;

    for (s = 0; s < n; s++) {
        len[s] = 0;
        if (freq[s] > 0) {
            lv[cnt].f = freq[s];
            lv[cnt++].s = (uint16_t)s;
        }
    }
    for (s = 0; cnt < 2; s++)          /* a second (or first) symbol */
        if (freq[s] == 0 && (cnt == 0 || lv[0].s != s)) {
            lv[cnt].f = 1;
            lv[cnt++].s = (uint16_t)s;
        }
    qsort(lv, (size_t)cnt, sizeof lv[0], leaf_cmp);
    for (;;) {
        /* two queues: the sorted leaves [0, cnt) and the internal nodes
         * [cnt, k) in the order made, whose weights never decrease */
        for (i = 0; i < cnt; i++)
            w[i] = lv[i].f;
        i = 0;
        j = cnt;
        for (k = cnt; k < 2 * cnt - 1; k++) {
            int a, b;
            a = (i < cnt && (j >= k || w[i] <= w[j])) ? i++ : j++;
            b = (i < cnt && (j >= k || w[i] <= w[j])) ? i++ : j++;
            w[k] = w[a] + w[b];
            parent[a] = parent[b] = (uint16_t)k;
        }
        depth[2 * cnt - 2] = 0;
        maxd = 0;
        for (k = 2 * cnt - 3; k >= 0; k--) {
            depth[k] = (uint16_t)(depth[parent[k]] + 1);
            if (k < cnt && depth[k] > maxd)
                maxd = depth[k];
        }
        if (maxd <= maxbits)
            break;
        for (i = 0; i < cnt; i++)
            lv[i].f = (lv[i].f >> 1) | 1;
        /* halving keeps the order up to ties, and ties may go either way */
        qsort(lv, (size_t)cnt, sizeof lv[0], leaf_cmp);
    }
    for (i = 0; i < cnt; i++)
        len[lv[i].s] = (uint8_t)depth[i];
}

/* Canonical codes for the lengths (3.2.2), bit-reversed for the LSB-first
 * writer. */
static void huff_codes(uint16_t *code, const uint8_t *len, int n)
{
    uint16_t count[16] = {0}, next[16];
    unsigned c = 0;
    int s, b;

    for (s = 0; s < n; s++)
        count[len[s]]++;
    count[0] = 0;
    for (b = 1; b < 16; b++) {
        c = (c + count[b - 1]) << 1;
        next[b] = (uint16_t)c;
    }
    for (s = 0; s < n; s++) {
        unsigned v, r = 0;
        if (len[s] == 0) {
            code[s] = 0;
            continue;
        }
        v = next[len[s]]++;
        for (b = 0; b < len[s]; b++)
            r |= ((v >> b) & 1u) << (len[s] - 1 - b);
        code[s] = (uint16_t)r;
    }
}

/* ---- blocks ---- */

/* Run-length code of the code lengths (3.2.7): symbols 0..15 are a
 * length, 16 repeats the previous one 3..6 times, 17 and 18 give 3..10
 * and 11..138 zeros.  sym/xv get the symbols and their extra values;
 * returns their count. */
static int cl_runs(uint8_t *sym, uint8_t *xv, const uint8_t *a, int n)
{
    int i = 0, m = 0;

    while (i < n) {
        int v = a[i], run = 1;
        while (i + run < n && a[i + run] == v)
            run++;
        i += run;
        if (v == 0) {
            while (run >= 11) {
                int r = run < 138 ? run : 138;
                sym[m] = 18;
                xv[m++] = (uint8_t)(r - 11);
                run -= r;
            }
            if (run >= 3) {
                sym[m] = 17;
                xv[m++] = (uint8_t)(run - 3);
                run = 0;
            }
        } else {
            sym[m] = (uint8_t)v;
            xv[m++] = 0;
            run--;
            while (run >= 3) {
                int r = run < 6 ? run : 6;
                sym[m] = 16;
                xv[m++] = (uint8_t)(r - 3);
                run -= r;
            }
        }
        while (run-- > 0) {
            sym[m] = (uint8_t)v;
            xv[m++] = 0;
        }
    }
    return m;
}

/* Write raw[0..n) as stored blocks, the last one final if last. */
static void put_stored(bits *b, const unsigned char *raw, size_t n, int last)
{
    do {
        size_t k = n < 65535 ? n : 65535;
        put(b, (last && k == n) ? 1u : 0u, 3);     /* BFINAL, BTYPE 00 */
        put_align(b);
        b->p[0] = (unsigned char)k;
        b->p[1] = (unsigned char)(k >> 8);
        b->p[2] = (unsigned char)~k;
        b->p[3] = (unsigned char)(~k >> 8);
        memcpy(b->p + 4, raw, k);
        b->p += 4 + k;
        raw += k;
        n -= k;
    } while (n > 0);
}

/* Write the block of ntok tokens in z->tok (with their frequencies in
 * z->lfreq and z->dfreq, end of block included) that encode raw[0..n):
 * dynamic Huffman codes, or stored when that is not larger. */
static void put_block(pngz *z, bits *b, const unsigned char *raw, size_t n,
                      size_t ntok, int last)
{
    uint8_t len[NLIT + NDIST], cl_len[NCL], sym[NLIT + NDIST],
        xv[NLIT + NDIST];
    uint16_t lcode[NLIT], dcode[NDIST], cl_code[NCL];
    uint32_t cl_freq[NCL] = {0};
    uint8_t *llen = len, *dlen;
    int hlit = NLIT, hdist = NDIST, hclen = NCL, m, i;
    uint64_t cost, stored;
    size_t t;

    huff_lengths(llen, z->lfreq, NLIT, 15);
    while (hlit > 257 && llen[hlit - 1] == 0)
        hlit--;
    /* the distance lengths follow the literal ones, for one run code */
    dlen = len + hlit;
    huff_lengths(dlen, z->dfreq, NDIST, 15);
    while (hdist > 1 && dlen[hdist - 1] == 0)
        hdist--;
    m = cl_runs(sym, xv, len, hlit + hdist);
    for (i = 0; i < m; i++)
        cl_freq[sym[i]]++;
    huff_lengths(cl_len, cl_freq, NCL, 7);
    while (hclen > 4 && cl_len[cl_order[hclen - 1]] == 0)
        hclen--;

    cost = 3 + 5 + 5 + 4 + 3 * (uint64_t)hclen;
    for (i = 0; i < NCL; i++)
        cost += (uint64_t)cl_freq[i] * (cl_len[i] + cl_extra[i]);
    for (i = 0; i < hlit; i++)
        cost += (uint64_t)z->lfreq[i] * llen[i];
    for (i = 0; i < 29; i++)
        cost += (uint64_t)z->lfreq[257 + i] * len_extra[i];
    for (i = 0; i < NDIST; i++)
        cost += (uint64_t)z->dfreq[i] * (dlen[i] + dist_extra[i]);
    stored = 8 * (uint64_t)n + 48 * (n / 65535 + 1);
    if (cost >= stored) {
        put_stored(b, raw, n, last);
        return;
    }

    huff_codes(lcode, llen, hlit);      /* llen[hlit..) is dlen now */
    huff_codes(dcode, dlen, NDIST);
    huff_codes(cl_code, cl_len, NCL);
    put(b, last ? 1u : 0u, 1);
    put(b, 2, 2);                                  /* BTYPE 10 */
    put(b, (uint32_t)(hlit - 257), 5);
    put(b, (uint32_t)(hdist - 1), 5);
    put(b, (uint32_t)(hclen - 4), 4);
    for (i = 0; i < hclen; i++)
        put(b, cl_len[cl_order[i]], 3);
    for (i = 0; i < m; i++)
        put(b, cl_code[sym[i]] | (uint32_t)xv[i] << cl_len[sym[i]],
            cl_len[sym[i]] + cl_extra[sym[i]]);
    for (t = 0; t < ntok; t++) {
        uint32_t k = z->tok[t];
        if (!(k & TOK_MATCH)) {
            put(b, lcode[k], llen[k]);
        } else {
            unsigned lc = k & 31, dc = (k >> 5) & 31, s = 257 + lc;
            put(b, lcode[s] | ((k >> 10) & 31) << llen[s],
                llen[s] + len_extra[lc]);
            put(b, dcode[dc] | ((k >> 15) & 0x1fff) << dlen[dc],
                dlen[dc] + dist_extra[dc]);
        }
    }
    put(b, lcode[256], llen[256]);
}

/* ---- matches ---- */

/* Bytes a[0..) equal to b[0..), at most max. */
static inline size_t match_len(const unsigned char *a,
                               const unsigned char *b, size_t max)
{
    size_t k = 0;

#if defined(__GNUC__) && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
    while (k + 8 <= max) {
        uint64_t x, y;
        memcpy(&x, a + k, 8);
        memcpy(&y, b + k, 8);
        if (x != y)
            return k + ((unsigned)__builtin_ctzll(x ^ y) >> 3);
        k += 8;
    }
#endif
    while (k < max && a[k] == b[k])
        k++;
    return k;
}

static inline uint32_t load32(const unsigned char *p)
{
    uint32_t v;
    memcpy(&v, p, 4);
    return v;
}

/* The code of distance d (1..32768) in the token's bits 5-9 and 15-27:
 * codes 2k and 2k+1 (k >= 1) cover d - 1 in [2^k, 2^(k+1)), k - 1 extra
 * bits each (3.2.5). */
static inline uint32_t dist_bits(size_t d)
{
    uint32_t x = (uint32_t)d - 1, k, c;

    if (x < 4)
        return x << 5;
    k = 31 - (uint32_t)__builtin_clz(x);
    c = 2 * k + ((x >> (k - 1)) & 1);
    return c << 5 | (x & ((1u << (k - 1)) - 1)) << 15;
}

size_t pngz_compress(pngz *z, unsigned char *out, size_t cap,
                     const unsigned char *in, size_t n, size_t bpp,
                     size_t stride)
{
    /* the row distance only where the window reaches it */
    size_t up = stride <= WINDOW ? stride : 0, i = 0;
    uint32_t dpix, dup, adler;
    bits b;

    if (z == NULL || cap < pngz_bound(n) || bpp < 1 || bpp > stride
        || bpp > WINDOW)
        return 0;
    dpix = dist_bits(bpp);
    dup = up ? dist_bits(up) : 0;
    memset(z->head, 0, sizeof z->head);
    out[0] = 0x78;              /* deflate, 32 KiB window */
    out[1] = 0x01;              /* fastest; (0x78 << 8 | 1) % 31 == 0 */
    b.buf = 0;
    b.cnt = 0;
    b.p = out + 2;
    do {
        size_t start = i, ntok = 0;
        memset(z->lfreq, 0, sizeof z->lfreq);
        memset(z->dfreq, 0, sizeof z->dfreq);
        while (i < n && ntok < PNGZ_TOKENS) {
            size_t max = n - i < MAX_MATCH ? n - i : MAX_MATCH, l = 0, l2;
            uint32_t dist = dpix;
            const unsigned char *p = in + i;
            if (max >= 4) {
                /* the next 4 bytes against the pixel before, the row
                 * above and the last place they were seen: one compare
                 * each, a match extended only where 4 bytes agree */
                uint32_t cur = load32(p), hv, c;
                hv = (cur * 0x9e3779b1u) >> (32 - HASH_BITS);
                c = z->head[hv];
                z->head[hv] = (uint32_t)(i + 1);
                if (i >= bpp && cur == load32(p - bpp))
                    l = 4 + match_len(p + 4, p + 4 - bpp, max - 4);
                if (up && i >= up && l < max && cur == load32(p - up)
                    && (l2 = 4 + match_len(p + 4, p + 4 - up, max - 4)) > l
                    && l2 >= MIN_UP) {
                    l = l2;
                    dist = dup;
                }
                if (l < 8 && c > 0 && i + 1 - c <= WINDOW
                    && cur == load32(in + c - 1)
                    && (l2 = 4 + match_len(p + 4, in + c + 3, max - 4)) > l) {
                    l = l2;
                    dist = dist_bits(i + 1 - c);
                }
            }
            if (l < MIN_RUN) {
                z->tok[ntok++] = *p;
                z->lfreq[*p]++;
                i++;
            } else {
                unsigned lc = z->len_code[l];
                z->tok[ntok++] = TOK_MATCH | lc | dist
                    | (uint32_t)(l - len_base[lc]) << 10;
                z->lfreq[257 + lc]++;
                z->dfreq[(dist >> 5) & 31]++;
                i += l;
            }
        }
        z->lfreq[256] = 1;
        put_block(z, &b, in + start, i - start, ntok, i == n);
    } while (i < n);
    put_align(&b);
    adler = libdeflate_adler32(1, in, n);
    b.p[0] = (unsigned char)(adler >> 24);
    b.p[1] = (unsigned char)(adler >> 16);
    b.p[2] = (unsigned char)(adler >> 8);
    b.p[3] = (unsigned char)adler;
    b.p += 4;
    assert((size_t)(b.p - out) <= cap);
    return (size_t)(b.p - out);
}
