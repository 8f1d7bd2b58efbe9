/*
 * fuzz_pair.c: the two-file volume readers on arbitrary bytes: a NIfTI
 * pair (.hdr + .img or .img.gz, volpack/vp_nifti.c) and a MetaImage .mhd
 * with its data file (volpack/vp_meta.c).  fuzz_volume.c reaches the
 * one-file forms (.nii, .nii.gz, .mha); here the first byte picks the
 * pair and the next two give where the header ends, so the header and
 * its data file are fuzzed together.  Both files are memory files
 * (memfd) reached through symlinks with the right names.  A header that
 * opens is read as a whole when it is small.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <unistd.h>

#include "fuzz.h"
#include "vp.h"

/* A memory file holding p[0..n) behind the symlink path. */
static int mem_file(const char *path, const uint8_t *p, size_t n)
{
    char link[64];
    int fd = memfd_create("fuzzpair", MFD_CLOEXEC);

    if (fd < 0)
        return -1;
    if (n > 0 && write(fd, p, n) != (ssize_t)n) {
        close(fd);
        return -1;
    }
    snprintf(link, sizeof link, "/proc/self/fd/%d", fd);
    unlink(path);
    if (symlink(link, path) != 0) {
        close(fd);
        return -1;
    }
    return fd;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static const char *hext[] = { ".hdr", ".hdr", ".mhd", ".img" };
    static const char *dext[] = { ".img", ".img.gz", ".raw", ".hdr" };
    char hp[128], dp[128], err[2400];
    vp_volfile vf;
    size_t split;
    int kind, fh, fdd, rc;

    if (size < 3)
        return 0;
    kind = data[0] & 3;
    split = ((size_t)data[1] << 8 | data[2]) % (size - 2);
    data += 3;
    size -= 3;
    snprintf(hp, sizeof hp, "/tmp/fuzzpair.%d%s", (int)getpid(), hext[kind]);
    /* the .mhd names its data file "fuzzpair.raw" (relative) */
    if (kind == 2)
        snprintf(dp, sizeof dp, "/tmp/fuzzpair.raw");
    else
        snprintf(dp, sizeof dp, "/tmp/fuzzpair.%d%s", (int)getpid(),
                 dext[kind]);
    fh = mem_file(hp, data, split);
    fdd = mem_file(dp, data + split, size - split);
    if (fh >= 0 && fdd >= 0) {
        rc = vp_volfile_open(&vf, hp, err, sizeof err);
        if (rc == 0) {
            size_t lo[3] = { 0, 0, 0 };
            size_t bytes = vf.dim[0] * vf.dim[1] * vf.dim[2] *
                           vp_type_size(vf.type);
            if (bytes > 0 && bytes <= ((size_t)1 << 22)) {
                void *v = malloc(bytes);
                if (v)
                    vp_volfile_read(&vf, lo, vf.dim, v, err, sizeof err);
                free(v);
            }
        } else if (err[0] == '\0') {
            abort();            /* every refusal says why */
        }
    }
    unlink(hp);
    unlink(dp);
    if (fh >= 0)
        close(fh);
    if (fdd >= 0)
        close(fdd);
    return 0;
}
