/*
 * outfile.c: safe output files (temporary file + rename, or in place for
 * devices and FIFOs), output patterns and output directories.  See
 * outfile.h.
 */
#include "outfile.h"

#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <stdio.h>
#include <string.h>
#include <sys/random.h>
#include <sys/stat.h>
#include <unistd.h>

/* ---- the registry of temporary files, for signal handlers ---- */

#define OUTFILE_SLOTS 8

static char reg_path[OUTFILE_SLOTS][4200];
static volatile sig_atomic_t reg_used[OUTFILE_SLOTS];  /* 0 free, 1 name
                                                        * being set, 2 a
                                                        * file to remove */

static int reg_claim(void)
{
    int i;
    for (i = 0; i < OUTFILE_SLOTS; i++) {
        int expect = 0;
        if (__atomic_compare_exchange_n((int *)&reg_used[i], &expect, 1, 0,
                                        __ATOMIC_SEQ_CST, __ATOMIC_SEQ_CST))
            return i;
    }
    return -1;
}

static void reg_release(int slot)
{
    if (slot >= 0)
        __atomic_store_n((int *)&reg_used[slot], 0, __ATOMIC_SEQ_CST);
}

void outfile_remove_temps(void)
{
    int i;
    for (i = 0; i < OUTFILE_SLOTS; i++)
        if (reg_used[i] == 2)
            unlink(reg_path[i]);
}

/* ---- opening ---- */

static void dir_and_base(const char *path, char *dir, size_t dlen,
                         const char **base)
{
    const char *slash = strrchr(path, '/');
    if (slash == NULL) {
        snprintf(dir, dlen, ".");
        *base = path;
    } else if (slash == path) {
        snprintf(dir, dlen, "/");
        *base = slash + 1;
    } else {
        snprintf(dir, dlen, "%.*s", (int)(slash - path), path);
        *base = slash + 1;
    }
}

/* 12 characters from [a-zA-Z0-9] out of the kernel's random source. */
static int random_tag(char *out)
{
    static const char set[] =
        "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789";
    unsigned char r[12];
    size_t got = 0;
    int i;

    while (got < sizeof r) {
        ssize_t k = getrandom(r + got, sizeof r - got, 0);
        if (k < 0 && errno == EINTR)
            continue;
        if (k < 0)
            return -1;
        got += (size_t)k;
    }
    for (i = 0; i < 12; i++)
        out[i] = set[r[i] % (sizeof set - 1)];
    out[12] = '\0';
    return 0;
}

static const char *kind_of(mode_t m)
{
    return S_ISDIR(m)    ? "a directory"
           : S_ISSOCK(m) ? "a socket"
           : S_ISBLK(m)  ? "a block device"
           : S_ISCHR(m)  ? "a character device"
           : S_ISFIFO(m) ? "a FIFO"
           : S_ISLNK(m)  ? "a symbolic link"
           : S_ISREG(m)  ? "a regular file"
                         : "not a regular file";
}

/* Write a character device or FIFO in place.  O_NONBLOCK: a FIFO
 * without a reader fails with ENXIO instead of blocking in open. */
static int open_in_place(outfile *of, FILE **f, char *err, size_t errlen)
{
    struct stat st;
    int fd = open(of->path, O_WRONLY | O_NONBLOCK | O_NOCTTY | O_CLOEXEC);
    int fl;

    if (fd < 0) {
        if (errno == ENXIO)
            snprintf(err, errlen, "cannot write '%s': it is a FIFO and "
                     "nothing reads from it", of->path);
        else
            snprintf(err, errlen, "cannot write '%s': %s", of->path,
                     strerror(errno));
        return -1;
    }
    /* the name may have changed since it was checked: never write into
     * a regular file through a link */
    if (fstat(fd, &st) != 0 || !(S_ISCHR(st.st_mode)
                                 || S_ISFIFO(st.st_mode))) {
        close(fd);
        snprintf(err, errlen, "cannot write '%s': it changed while being "
                 "opened", of->path);
        return -1;
    }
    fl = fcntl(fd, F_GETFL);
    if (fl >= 0)
        fcntl(fd, F_SETFL, fl & ~O_NONBLOCK);
    *f = fdopen(fd, "wb");
    if (*f == NULL) {
        close(fd);
        snprintf(err, errlen, "cannot write '%s': %s", of->path,
                 strerror(errno));
        return -1;
    }
    return 0;
}

int outfile_open(outfile *of, FILE **f, const char *path, char *err,
                 size_t errlen)
{
    struct stat st;
    char dir[4096], tag[13];
    const char *base;
    int tries, fd = -1;

    *f = NULL;
    of->tmp[0] = '\0';
    of->slot = -1;
    if (snprintf(of->path, sizeof of->path, "%s", path)
        >= (int)sizeof of->path || path[0] == '\0') {
        snprintf(err, errlen, "bad output path '%.200s' (expected 1..%zu "
                 "characters)", path, sizeof of->path - 1);
        return -1;
    }
    if (lstat(path, &st) == 0) {
        if (S_ISLNK(st.st_mode)) {
            struct stat t;
            if (stat(path, &t) == 0
                && (S_ISCHR(t.st_mode) || S_ISFIFO(t.st_mode)))
                return open_in_place(of, f, err, errlen);
            snprintf(err, errlen, "cannot write '%s': it is a symbolic "
                     "link (to %s); refusing to replace it or to write "
                     "through it (name the target instead)", path,
                     stat(path, &t) == 0 ? kind_of(t.st_mode)
                                         : "nothing");
            return -1;
        }
        if (S_ISCHR(st.st_mode) || S_ISFIFO(st.st_mode))
            return open_in_place(of, f, err, errlen);
        if (!S_ISREG(st.st_mode)) {
            snprintf(err, errlen, "cannot write '%s': it is %s (expected "
                     "a regular file, a character device or a FIFO)", path,
                     kind_of(st.st_mode));
            return -1;
        }
    } else if (errno != ENOENT) {
        snprintf(err, errlen, "cannot write '%s': %s", path,
                 strerror(errno));
        return -1;
    }

    dir_and_base(path, dir, sizeof dir, &base);
    of->slot = reg_claim();
    for (tries = 0; tries < 100; tries++) {
        if (random_tag(tag) != 0) {
            snprintf(err, errlen, "cannot write '%s': no random name for "
                     "a temporary file: %s", path, strerror(errno));
            goto out_release;
        }
        if (snprintf(of->tmp, sizeof of->tmp, "%s/.%.200s.%s.tmp", dir,
                     base, tag) >= (int)sizeof of->tmp) {
            snprintf(err, errlen, "cannot write '%s': path too long",
                     path);
            goto out_release;
        }
        if (of->slot >= 0)
            memcpy(reg_path[of->slot], of->tmp, strlen(of->tmp) + 1);
        /* O_EXCL with O_CREAT never follows a symbolic link, even a
         * dangling one; O_NOFOLLOW says so twice */
        fd = open(of->tmp, O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW
                               | O_CLOEXEC, 0666);
        if (fd >= 0 || errno != EEXIST)
            break;
    }
    if (fd < 0) {
        snprintf(err, errlen, "cannot write '%s': cannot create a "
                 "temporary file in '%s': %s", path, dir, strerror(errno));
        goto out_release;
    }
    if (of->slot >= 0)
        reg_used[of->slot] = 2;
    *f = fdopen(fd, "wb");
    if (*f == NULL) {
        snprintf(err, errlen, "cannot write '%s': %s", path,
                 strerror(errno));
        close(fd);
        unlink(of->tmp);
        goto out_release;
    }
    return 0;

out_release:
    reg_release(of->slot);
    of->slot = -1;
    of->tmp[0] = '\0';
    return -1;
}

int outfile_commit(outfile *of, FILE *f, char *err, size_t errlen)
{
    int rc = 0;

    if (fflush(f) != 0 || ferror(f)) {
        snprintf(err, errlen, "cannot write '%s': %s", of->path,
                 strerror(errno ? errno : EIO));
        rc = -1;
    }
    if (fclose(f) != 0 && rc == 0) {
        snprintf(err, errlen, "cannot write '%s': %s", of->path,
                 strerror(errno));
        rc = -1;
    }
    if (of->tmp[0] == '\0')
        return rc;
    if (rc == 0 && rename(of->tmp, of->path) != 0) {
        snprintf(err, errlen, "cannot write '%s': %s", of->path,
                 strerror(errno));
        rc = -1;
    }
    if (rc != 0)
        unlink(of->tmp);
    reg_release(of->slot);
    of->slot = -1;
    of->tmp[0] = '\0';
    return rc;
}

void outfile_abort(outfile *of, FILE *f)
{
    if (f)
        fclose(f);
    if (of->tmp[0]) {
        unlink(of->tmp);
        reg_release(of->slot);
    }
    of->slot = -1;
    of->tmp[0] = '\0';
}

/* ---- patterns ---- */

/* Parse the conversion at p (just after '%'): flags '0'/'-', width up
 * to 3 digits, then 'd' or 'i'.  Returns its length or -1. */
static int conv_len(const char *p, int *zero, int *left, int *width)
{
    int n = 0;

    *zero = *left = *width = 0;
    while (p[n] == '0' || p[n] == '-') {
        if (p[n] == '0')
            *zero = 1;
        else
            *left = 1;
        n++;
    }
    while (p[n] >= '0' && p[n] <= '9') {
        *width = *width * 10 + (p[n] - '0');
        if (++n > 6)
            return -1;
    }
    if (*width > 255)
        return -1;
    if (p[n] != 'd' && p[n] != 'i')
        return -1;
    return n + 1;
}

int outfile_pattern_check(const char *pattern, int *nconv, char *err,
                          size_t errlen)
{
    const char *q;
    int n = 0, zero, left, width, k;

    *nconv = 0;
    for (q = pattern; *q; q++) {
        if (*q != '%')
            continue;
        if (q[1] == '%') {
            q++;
            continue;
        }
        k = conv_len(q + 1, &zero, &left, &width);
        if (k < 0) {
            snprintf(err, errlen, "bad value for '-o': '%s' (expected one "
                     "integer conversion such as %%d or %%04d, and %%%% "
                     "for a percent sign; '%.8s' is not one)", pattern, q);
            return -1;
        }
        if (++n > 1) {
            snprintf(err, errlen, "bad value for '-o': '%s' (expected at "
                     "most one integer conversion such as %%04d)",
                     pattern);
            return -1;
        }
        q += k;
        if (*q == '\0')
            break;
    }
    if (pattern[0] == '\0') {
        snprintf(err, errlen, "bad value for '-o': '' (expected a file "
                 "name pattern such as frame%%04d.png)");
        return -1;
    }
    *nconv = n;
    return 0;
}

int outfile_pattern_format(char *out, size_t len, const char *pattern,
                           int index)
{
    size_t o = 0;
    const char *q;
    int zero, left, width, k;

    if (len == 0)
        return -1;
    for (q = pattern; *q; q++) {
        char num[300];
        size_t nl;
        if (*q != '%') {
            if (o + 1 >= len)
                return -1;
            out[o++] = *q;
            continue;
        }
        if (q[1] == '%') {
            if (o + 1 >= len)
                return -1;
            out[o++] = '%';
            q++;
            continue;
        }
        k = conv_len(q + 1, &zero, &left, &width);
        if (k < 0)
            return -1;
        if (left)
            snprintf(num, sizeof num, "%-*d", width, index);
        else if (zero)
            snprintf(num, sizeof num, "%0*d", width, index);
        else
            snprintf(num, sizeof num, "%*d", width, index);
        nl = strlen(num);
        if (o + nl >= len)
            return -1;
        memcpy(out + o, num, nl);
        o += nl;
        q += k;
    }
    out[o] = '\0';
    return 0;
}

/* ---- directories ---- */

int outfile_dir_prepare(const char *path, char *err, size_t errlen)
{
    char dir[4096];
    const char *base;
    struct stat st;
    size_t i;

    dir_and_base(path, dir, sizeof dir, &base);
    if (base[0] == '\0') {
        snprintf(err, errlen, "bad output name '%s' (it names a directory; "
                 "expected a file name)", path);
        return -1;
    }
    if (stat(dir, &st) == 0) {
        if (!S_ISDIR(st.st_mode)) {
            snprintf(err, errlen, "cannot write '%s': '%s' is not a "
                     "directory", path, dir);
            return -1;
        }
        if (access(dir, W_OK | X_OK) != 0) {
            snprintf(err, errlen, "cannot write '%s': directory '%s': %s",
                     path, dir, strerror(errno));
            return -1;
        }
        return 0;
    }
    /* mkdir -p: create each missing component in turn */
    for (i = 1; dir[i - 1]; i++) {
        char c = dir[i];
        if (c != '/' && c != '\0')
            continue;
        dir[i] = '\0';
        if (mkdir(dir, 0777) != 0 && errno != EEXIST) {
            snprintf(err, errlen, "cannot write '%s': cannot create "
                     "directory '%s': %s", path, dir, strerror(errno));
            return -1;
        }
        dir[i] = c;
        if (c == '\0')
            break;
    }
    if (stat(dir, &st) != 0 || !S_ISDIR(st.st_mode)) {
        snprintf(err, errlen, "cannot write '%s': '%s' is not a directory",
                 path, dir);
        return -1;
    }
    return 0;
}
