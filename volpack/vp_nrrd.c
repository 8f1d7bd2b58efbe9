/*
 * vp_nrrd.c: the NRRD reader behind vp_volfile_open() (vp.h): Teem's
 * "nearly raw raster data" (NRRD0001..NRRD0005), .nrrd with an attached
 * header, .nhdr with a detached one, raw or gzip encoding, every NRRD
 * scalar type name, and the orientation fields (spacings, or space with
 * space directions and space origin; RAS and LAS are turned into LPS).
 * Definition: https://teem.sourceforge.net/nrrd/format.html.
 *
 * Our own reader: we need only the header (each PE reads its brick with
 * vp_io.c), and read every field we use; Teem's libteem-dev would add a
 * large library for the same few lines.  Errors name the file and the
 * field; nothing here prints or exits.
 */
#include "vp_io_internal.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <unistd.h>

#define NRRD_HEADER_MAX (1u << 20)      /* longest header we accept */

/* ---- NRRD ---- */

/* The header fields that matter to us, as text until checked. */
typedef struct nrrd_hdr {
    char type[64];
    char encoding[64];
    char endian[64];
    char sizes[256];
    char spacings[512];
    char dirs[1024];            /* space directions */
    char space[128];
    char sorigin[512];          /* space origin */
    char sdim[64];              /* space dimension */
    char datafile[1024];
    long long dimension;        /* -1 = missing */
    long long lineskip;         /* 0 default */
    long long byteskip;         /* 0 default, -1 = data at the end */
    int have_type, have_encoding, have_endian, have_sizes, have_spacings;
    int have_dirs, have_datafile, have_lineskip, have_byteskip;
    int have_space, have_sorigin, have_sdim;
    uint64_t data_start;        /* byte after the blank line (attached) */
    int attached;               /* a blank line ended the header */
} nrrd_hdr;

static void trim(char *s)
{
    size_t n = strlen(s), i = 0;

    while (n > 0 && (s[n - 1] == ' ' || s[n - 1] == '\t' ||
                     s[n - 1] == '\r' || s[n - 1] == '\n'))
        s[--n] = '\0';
    while (s[i] == ' ' || s[i] == '\t')
        i++;
    if (i)
        memmove(s, s + i, n - i + 1);
}

/* Parse a whole decimal integer (optional sign); 0 on success. */
static int parse_ll(const char *s, long long *v)
{
    char *end;

    errno = 0;
    *v = strtoll(s, &end, 10);
    if (end == s || errno != 0)
        return -1;
    while (*end == ' ' || *end == '\t')
        end++;
    return *end ? -1 : 0;
}

/* Split s into at most max whitespace-separated unsigned integers.
 * Returns the count, or -1 when a token is not a number. */
static int parse_sizes(const char *s, long long *v, int max)
{
    int n = 0;

    while (*s) {
        char *end;

        while (*s == ' ' || *s == '\t')
            s++;
        if (!*s)
            break;
        if (n == max)
            return max + 1;
        if (!(*s >= '0' && *s <= '9'))
            return -1;
        errno = 0;
        v[n] = strtoll(s, &end, 10);
        if (errno || (*end && *end != ' ' && *end != '\t'))
            return -1;
        n++;
        s = end;
    }
    return n;
}

/* Copy a field's text into a fixed buffer, rejecting duplicates. */
static int nrrd_set(char *dst, size_t dstlen, int *have, const char *val,
                    const char *path, const char *field, char *err,
                    size_t errlen)
{
    if (*have)
        return vpio_fail(err, errlen, VP_ERR_FORMAT,
                       "'%s': field '%s' appears twice (expected once)",
                       path, field);
    if (strlen(val) >= dstlen)
        return vpio_fail(err, errlen, VP_ERR_FORMAT,
                       "'%s': field '%s' is too long (%zu bytes, expected "
                       "at most %zu)", path, field, strlen(val), dstlen - 1);
    memcpy(dst, val, strlen(val) + 1);
    *have = 1;
    return 0;
}

/* One "field: value" line of the header. */
static int nrrd_field(nrrd_hdr *h, const char *field, const char *val,
                      const char *path, char *err, size_t errlen)
{
    long long v;

    if (strcasecmp(field, "type") == 0)
        return nrrd_set(h->type, sizeof h->type, &h->have_type, val, path,
                        "type", err, errlen);
    if (strcasecmp(field, "encoding") == 0)
        return nrrd_set(h->encoding, sizeof h->encoding, &h->have_encoding,
                        val, path, "encoding", err, errlen);
    if (strcasecmp(field, "endian") == 0)
        return nrrd_set(h->endian, sizeof h->endian, &h->have_endian, val,
                        path, "endian", err, errlen);
    if (strcasecmp(field, "sizes") == 0)
        return nrrd_set(h->sizes, sizeof h->sizes, &h->have_sizes, val,
                        path, "sizes", err, errlen);
    if (strcasecmp(field, "spacings") == 0)
        return nrrd_set(h->spacings, sizeof h->spacings, &h->have_spacings,
                        val, path, "spacings", err, errlen);
    if (strcasecmp(field, "space directions") == 0)
        return nrrd_set(h->dirs, sizeof h->dirs, &h->have_dirs, val, path,
                        "space directions", err, errlen);
    if (strcasecmp(field, "space") == 0)
        return nrrd_set(h->space, sizeof h->space, &h->have_space, val, path,
                        "space", err, errlen);
    if (strcasecmp(field, "space origin") == 0)
        return nrrd_set(h->sorigin, sizeof h->sorigin, &h->have_sorigin, val,
                        path, "space origin", err, errlen);
    if (strcasecmp(field, "space dimension") == 0)
        return nrrd_set(h->sdim, sizeof h->sdim, &h->have_sdim, val, path,
                        "space dimension", err, errlen);
    if (strcasecmp(field, "data file") == 0 ||
        strcasecmp(field, "datafile") == 0) {
        /* "LIST" (file names follow) and "FORMAT MIN MAX STEP" name
         * several files: one brick per file is not supported */
        if (val[0] == '\0' || strcmp(val, "LIST") == 0 ||
            strncmp(val, "LIST ", 5) == 0 || strchr(val, '%'))
            return vpio_fail(err, errlen, VP_ERR_FORMAT,
                           "'%s': field 'data file' is '%s' (expected one "
                           "file name; lists and formats are not "
                           "supported)", path, val);
        return nrrd_set(h->datafile, sizeof h->datafile, &h->have_datafile,
                        val, path, "data file", err, errlen);
    }
    if (strcasecmp(field, "dimension") == 0) {
        if (h->dimension != -1)
            return vpio_fail(err, errlen, VP_ERR_FORMAT,
                           "'%s': field 'dimension' appears twice (expected "
                           "once)", path);
        if (parse_ll(val, &v) != 0 || v < 0)
            return vpio_fail(err, errlen, VP_ERR_FORMAT,
                           "'%s': field 'dimension' is '%s' (expected 3)",
                           path, val);
        h->dimension = v;
        return 0;
    }
    if (strcasecmp(field, "line skip") == 0 ||
        strcasecmp(field, "lineskip") == 0) {
        if (h->have_lineskip)
            return vpio_fail(err, errlen, VP_ERR_FORMAT,
                           "'%s': field 'line skip' appears twice (expected "
                           "once)", path);
        if (parse_ll(val, &v) != 0 || v < 0)
            return vpio_fail(err, errlen, VP_ERR_FORMAT,
                           "'%s': field 'line skip' is '%s' (expected an "
                           "integer >= 0)", path, val);
        h->lineskip = v;
        h->have_lineskip = 1;
        return 0;
    }
    if (strcasecmp(field, "byte skip") == 0 ||
        strcasecmp(field, "byteskip") == 0) {
        if (h->have_byteskip)
            return vpio_fail(err, errlen, VP_ERR_FORMAT,
                           "'%s': field 'byte skip' appears twice (expected "
                           "once)", path);
        if (parse_ll(val, &v) != 0 || v < -1)
            return vpio_fail(err, errlen, VP_ERR_FORMAT,
                           "'%s': field 'byte skip' is '%s' (expected an "
                           "integer >= -1)", path, val);
        h->byteskip = v;
        h->have_byteskip = 1;
        return 0;
    }
    if (strcasecmp(field, "block size") == 0 ||
        strcasecmp(field, "blocksize") == 0)
        return vpio_fail(err, errlen, VP_ERR_FORMAT,
                       "'%s': field 'block size' is not supported (expected "
                       "a scalar type)", path);
    /* Everything else (content, labels, units, kinds, centers, min/max,
     * ...) does not change where the voxels are or where they lie. */
    return 0;
}

/* Parse one NRRD vector "(a,b,c)" at *s into v; advances *s.  Returns
 * 0, or -1 when the text is not three finite numbers in parentheses. */
static int nrrd_vector(const char **sp, double v[3])
{
    const char *s = *sp;
    int n;

    while (*s == ' ' || *s == '\t')
        s++;
    if (*s != '(')
        return -1;
    s++;
    for (n = 0; n < 3; n++) {
        char *end;

        while (*s == ' ')
            s++;
        v[n] = strtod(s, &end);
        if (end == s || !isfinite(v[n]))
            return -1;
        s = end;
        while (*s == ' ')
            s++;
        if (n < 2 && *s++ != ',')
            return -1;
    }
    if (*s != ')')
        return -1;
    *sp = s + 1;
    return 0;
}

/* What the NRRD "space" names mean for us: the sign to apply to world x
 * and y to get LPS, or 0 for spaces without patient meaning. */
static int nrrd_space(const char *name, int *space, double flip[3])
{
    static const struct { const char *a, *b; int fx, fy; } sp[] = {
        {"left-posterior-superior", "LPS", 1, 1},
        {"right-anterior-superior", "RAS", -1, -1},
        {"left-anterior-superior", "LAS", 1, -1},
        {"scanner-xyz", NULL, 0, 0},
        {"3D-right-handed", NULL, 0, 0},
        {"3D-left-handed", NULL, 0, 0},
    };
    size_t i;

    for (i = 0; i < sizeof sp / sizeof sp[0]; i++)
        if (strcasecmp(name, sp[i].a) == 0 ||
            (sp[i].b && strcasecmp(name, sp[i].b) == 0)) {
            *space = sp[i].fx ? VP_SPACE_LPS : VP_SPACE_NONE;
            flip[0] = sp[i].fx ? sp[i].fx : 1;
            flip[1] = sp[i].fy ? sp[i].fy : 1;
            flip[2] = 1;
            return 0;
        }
    return -1;
}

/* The index-to-world transform from "spacings", or "space" with "space
 * directions" and "space origin". */
static int nrrd_geom(vp_volfile *vf, const nrrd_hdr *h, char *err,
                     size_t errlen)
{
    const char *p = vf->path;
    double col[3][3] = {{0}}, org[3] = {0, 0, 0}, flip[3] = {1, 1, 1};
    int a, c, space = VP_SPACE_NONE;

    if (h->have_spacings && h->have_dirs)
        return vpio_fail(err, errlen, VP_ERR_FORMAT,
                         "'%s': fields 'spacings' and 'space directions' "
                         "both given (expected one of them)", p);
    if (h->have_spacings) {
        const char *s = h->spacings;
        for (a = 0; a < 3; a++) {
            char *end;
            double v = strtod(s, &end);
            if (end == s)
                return vpio_fail(err, errlen, VP_ERR_FORMAT,
                                 "'%s': field 'spacings' is '%s' (expected "
                                 "3 numbers)", p, h->spacings);
            if (!isfinite(v) || v <= 0)
                return vpio_fail(err, errlen, VP_ERR_FORMAT,
                                 "'%s': field 'spacings' is '%s': axis %d "
                                 "spacing %g (expected a finite number "
                                 "> 0)", p, h->spacings, a, v);
            col[a][a] = v;
            s = end;
        }
        while (*s == ' ' || *s == '\t')
            s++;
        if (*s)
            return vpio_fail(err, errlen, VP_ERR_FORMAT,
                             "'%s': field 'spacings' is '%s' (expected 3 "
                             "numbers, one per axis)", p, h->spacings);
        return vpio_geom_set(vf, col, org, VP_SPACE_NONE, p, "spacings",
                             err, errlen);
    }
    if (h->have_space && h->have_sdim)
        return vpio_fail(err, errlen, VP_ERR_FORMAT,
                         "'%s': fields 'space' and 'space dimension' both "
                         "given (expected one of them)", p);
    if (h->have_space && nrrd_space(h->space, &space, flip) != 0)
        return vpio_fail(err, errlen, VP_ERR_FORMAT,
                         "'%s': field 'space' is '%s' (expected "
                         "left-posterior-superior, right-anterior-superior, "
                         "left-anterior-superior or their LPS/RAS/LAS "
                         "names, scanner-xyz, 3D-right-handed)", p,
                         h->space);
    if (h->have_sdim) {
        long long v;
        if (parse_ll(h->sdim, &v) != 0 || v != 3)
            return vpio_fail(err, errlen, VP_ERR_FORMAT,
                             "'%s': field 'space dimension' is '%s' "
                             "(expected 3)", p, h->sdim);
    }
    /* NRRD wants 'space' or 'space dimension' before 'space directions';
     * without either, the directions are taken in a space without
     * patient meaning (as 'space dimension: 3') */
    if (!h->have_dirs) {
        if (h->have_space || h->have_sdim)
            return vpio_fail(err, errlen, VP_ERR_FORMAT,
                             "'%s': field 'space' given without 'space "
                             "directions' (expected 3 vectors)", p);
        return 0;               /* no geometry: the defaults */
    }
    {
        const char *s = h->dirs;
        for (a = 0; a < 3; a++)
            if (nrrd_vector(&s, col[a]) != 0)
                return vpio_fail(err, errlen, VP_ERR_FORMAT,
                                 "'%s': field 'space directions' is '%s': "
                                 "axis %d (expected 3 vectors '(x,y,z)' of "
                                 "finite numbers, one per axis)", p,
                                 h->dirs, a);
        while (*s == ' ' || *s == '\t')
            s++;
        if (*s)
            return vpio_fail(err, errlen, VP_ERR_FORMAT,
                             "'%s': field 'space directions' is '%s' "
                             "(expected exactly 3 vectors, one per axis)",
                             p, h->dirs);
    }
    if (h->have_sorigin) {
        const char *s = h->sorigin;
        if (nrrd_vector(&s, org) != 0)
            return vpio_fail(err, errlen, VP_ERR_FORMAT,
                             "'%s': field 'space origin' is '%s' (expected "
                             "'(x,y,z)' of finite numbers)", p, h->sorigin);
    }
    for (c = 0; c < 3; c++) {
        org[c] = org[c] * flip[c] + 0.0;
        for (a = 0; a < 3; a++)
            col[a][c] = col[a][c] * flip[c] + 0.0;
    }
    return vpio_geom_set(vf, col, org, space, p, "space directions", err,
                         errlen);
}

/* Parse the header text buf[0..len) (len < buffer size, NUL-terminated
 * at len).  eof: the buffer holds the whole file. */
static int nrrd_parse(nrrd_hdr *h, char *buf, size_t len, int eof,
                      const char *path, char *err, size_t errlen)
{
    size_t pos = 0;
    int lineno = 0, rc;

    memset(h, 0, sizeof *h);
    h->dimension = -1;
    while (pos < len) {
        char *line = buf + pos, *nl = memchr(line, '\n', len - pos);
        char *sep;

        lineno++;
        if (!nl) {
            if (!eof)
                return vpio_fail(err, errlen, VP_ERR_FORMAT,
                               "'%s': header is longer than %u bytes "
                               "(expected a blank line ending it)", path,
                               NRRD_HEADER_MAX);
            nl = buf + len;     /* last line without a newline */
        }
        *nl = '\0';
        pos = (size_t)(nl - buf) + 1;
        if (nl > line && nl[-1] == '\r')
            nl[-1] = '\0';
        if (lineno == 1) {
            /* NRRD0001..NRRD0005, and the early NRRD00.01 */
            if (!(strncmp(line, "NRRD000", 7) == 0 && line[7] >= '1' &&
                  line[7] <= '5' && line[8] == '\0') &&
                strcmp(line, "NRRD00.01") != 0)
                return vpio_fail(err, errlen, VP_ERR_FORMAT,
                               "'%s': bad magic '%.20s' (expected "
                               "NRRD0001..NRRD0005)", path, line);
            continue;
        }
        if (line[0] == '\0') {
            h->attached = 1;
            h->data_start = pos > len ? len : pos;
            return 0;
        }
        if (line[0] == '#')
            continue;
        sep = strstr(line, ": ");
        {
            const char *kv = strstr(line, ":=");
            if (kv && (!sep || kv < sep))
                continue;       /* "key:=value" pair: not a field */
        }
        if (!sep) {
            size_t n = strlen(line);
            if (n > 0 && line[n - 1] == ':')
                sep = line + n - 1;     /* "field:" with empty value */
            else
                return vpio_fail(err, errlen, VP_ERR_FORMAT,
                               "'%s': header line %d is '%.40s' (expected "
                               "'field: value')", path, lineno, line);
        }
        *sep = '\0';
        {
            char *val = sep[1] ? sep + 2 : sep + 1;
            trim(line);
            trim(val);
            rc = nrrd_field(h, line, val, path, err, errlen);
            if (rc)
                return rc;
        }
    }
    if (lineno == 0)
        return vpio_fail(err, errlen, VP_ERR_FORMAT,
                       "'%s': file is empty (expected a NRRD header)", path);
    return 0;           /* header ended at end of file: detached */
}

/* Skip n lines of datapath from byte start; *off gets the byte after the
 * n-th newline. */
static int nrrd_skip_lines(int fd, uint64_t start, long long n, uint64_t *off,
                           const char *dpath, char *err, size_t errlen)
{
    unsigned char buf[16384];
    uint64_t at = start;

    while (n > 0) {
        size_t got = 0, i;
        int r = vpio_pread_full(fd, buf, sizeof buf, at, &got);

        if (r < 0)
            return vpio_fail(err, errlen, VP_ERR_IO, "cannot read '%s': %s",
                           dpath, strerror(errno));
        for (i = 0; i < got && n > 0; i++)
            if (buf[i] == '\n')
                n--;
        at += i;
        if (n > 0 && r == 1)
            return vpio_fail(err, errlen, VP_ERR_IO,
                           "'%s': file ends at byte %llu before the lines "
                           "of field 'line skip' were skipped", dpath,
                           (vpio_ull)at);
    }
    *off = at;
    return 0;
}

int vpio_nrrd_open(vp_volfile *vf, int fd, uint64_t fsize, char *err,
                   size_t errlen)
{
    const char *p = vf->path;
    size_t got = 0;
    char *buf;
    nrrd_hdr h;
    long long sz[4];
    int rc, n, i, dfd = -1;
    uint64_t dsize = fsize, off, nbytes;

    if ((rc = vpio_read_head(fd, fsize, NRRD_HEADER_MAX, &buf, &got, p, err,
                             errlen)))
        return rc;
    rc = nrrd_parse(&h, buf, got, got == fsize, p, err, errlen);
    free(buf);
    if (rc)
        return rc;

    if (h.dimension == -1)
        return vpio_fail(err, errlen, VP_ERR_FORMAT,
                       "'%s': missing field 'dimension' (expected 3)", p);
    if (h.dimension != 3)
        return vpio_fail(err, errlen, VP_ERR_FORMAT,
                       "'%s': field 'dimension' is %lld (expected 3)", p,
                       h.dimension);
    if (!h.have_type)
        return vpio_fail(err, errlen, VP_ERR_FORMAT,
                       "'%s': missing field 'type' (expected a NRRD "
                       "scalar type such as uchar, short, float)", p);
    vf->file_type = vp_ftype_parse(h.type);
    if (vf->file_type == VP_FTYPE_NONE)
        return vpio_fail(err, errlen, VP_ERR_FORMAT,
                       "'%s': field 'type' is '%s' (expected int8, uint8, "
                       "int16, uint16, int32, uint32, float or double, in "
                       "any NRRD spelling)", p, h.type);
    vf->slope = 1.0;
    vf->type = vpio_delivered_type(vf->file_type, 1.0, 0.0);
    if (!h.have_sizes)
        return vpio_fail(err, errlen, VP_ERR_FORMAT,
                       "'%s': missing field 'sizes' (expected 3 sizes, "
                       "1..%d each)", p, VP_MAX_DIM);
    n = parse_sizes(h.sizes, sz, 3);
    if (n != 3)
        return vpio_fail(err, errlen, VP_ERR_FORMAT,
                       "'%s': field 'sizes' is '%s' (expected 3 sizes, "
                       "1..%d each)", p, h.sizes, VP_MAX_DIM);
    for (i = 0; i < 3; i++)
        if (sz[i] < 1 || sz[i] > VP_MAX_DIM)
            return vpio_fail(err, errlen, VP_ERR_FORMAT,
                           "'%s': field 'sizes' is %lldx%lldx%lld (expected "
                           "1..%d per axis)", p, sz[0], sz[1], sz[2],
                           VP_MAX_DIM);
    if (!h.have_encoding)
        return vpio_fail(err, errlen, VP_ERR_FORMAT,
                       "'%s': missing field 'encoding' (expected raw or "
                       "gzip)", p);
    if (strcasecmp(h.encoding, "raw") == 0)
        vf->gzip = 0;
    else if (strcasecmp(h.encoding, "gzip") == 0 ||
             strcasecmp(h.encoding, "gz") == 0)
        vf->gzip = VP_ZIP_GZIP;
    else
        return vpio_fail(err, errlen, VP_ERR_FORMAT,
                       "'%s': field 'encoding' is '%s' (expected raw or "
                       "gzip)", p, h.encoding);
    vf->big_endian = 0;
    if (h.have_endian) {
        if (strcasecmp(h.endian, "little") == 0)
            vf->big_endian = 0;
        else if (strcasecmp(h.endian, "big") == 0)
            vf->big_endian = 1;
        else
            return vpio_fail(err, errlen, VP_ERR_FORMAT,
                           "'%s': field 'endian' is '%s' (expected little "
                           "or big)", p, h.endian);
    } else if (vp_ftype_size(vf->file_type) > 1) {
        return vpio_fail(err, errlen, VP_ERR_FORMAT,
                       "'%s': missing field 'endian' (expected little or "
                       "big for type '%s')", p, h.type);
    }
    vp_volfile_geom_default(vf);
    for (i = 0; i < 3; i++)
        vf->dim[i] = (size_t)sz[i];
    rc = nrrd_geom(vf, &h, err, errlen);
    if (rc)
        return rc;
    nbytes = vpio_data_bytes(vf->dim, vf->file_type);

    /* Where the data is: attached after the blank line, or the file
     * named by 'data file', relative to the header's directory. */
    if (h.have_datafile) {
        rc = vpio_data_path(vf->datapath, sizeof vf->datapath, p, h.datafile,
                            "data file", err, errlen);
        if (rc)
            return rc;
        off = 0;
    } else if (h.attached) {
        rc = vpio_make_abs(vf->datapath, sizeof vf->datapath, vf->path, p, err,
                      errlen);
        if (rc)
            return rc;
        off = h.data_start;
    } else {
        return vpio_fail(err, errlen, VP_ERR_FORMAT,
                       "'%s': missing field 'data file' (expected it in a "
                       "detached header, or a blank line before attached "
                       "data)", p);
    }

    if (h.have_datafile) {
        dfd = vpio_open_rd(vf->datapath, &dsize, err, errlen, p);
        if (dfd < 0)
            return dfd;
    } else {
        dfd = fd;
    }
    rc = 0;
    if (h.lineskip > 0)
        rc = nrrd_skip_lines(dfd, off, h.lineskip, &off, vf->datapath, err,
                             errlen);
    if (!rc && vf->gzip) {
        if (h.byteskip != 0)
            rc = vpio_fail(err, errlen, VP_ERR_FORMAT,
                         "'%s': field 'byte skip' is %lld with gzip "
                         "encoding (expected 0)", p, h.byteskip);
        else
            rc = vpio_check_gzip(dfd, off, dsize, nbytes, vf->datapath,
                                 "voxels", err, errlen);
    } else if (!rc) {
        if (h.byteskip == -1) {
            if (!vpio_span_fits(dsize, off, nbytes))
                rc = vpio_fail(err, errlen, VP_ERR_IO,
                             "'%s': file is truncated at %llu bytes "
                             "(expected %llu data bytes after byte %llu)",
                             vf->datapath, (vpio_ull)dsize, (vpio_ull)nbytes,
                             (vpio_ull)off);
            else
                off = dsize - nbytes;
        } else {
            off += (uint64_t)h.byteskip;    /* both < 2^63: no wrap */
            if (!vpio_span_fits(dsize, off, nbytes))
                rc = vpio_fail(err, errlen, VP_ERR_IO,
                             "'%s': file is truncated at %llu bytes "
                             "(expected %llu-byte header + %zux%zux%zu %s = "
                             "%llu bytes)", vf->datapath, (vpio_ull)dsize,
                             (vpio_ull)off, vf->dim[0], vf->dim[1], vf->dim[2],
                             vp_ftype_name(vf->file_type), (vpio_ull)(off + nbytes));
        }
    }
    if (dfd != fd)
        close(dfd);
    if (rc)
        return rc;
    vf->format = VP_FMT_NRRD;
    vf->offset = off;
    return 0;
}

