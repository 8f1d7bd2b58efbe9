/*
 * fuzz_volume.c: every volume header reader (volpack/vp_io.c: NRRD
 * attached and detached, .den, raw layouts, and whatever else
 * vp_volfile_open recognises) on arbitrary bytes.  The bytes become a
 * memory file (memfd, a regular file) opened by its /proc path; the
 * first byte picks the name it is opened under (.nrrd, .nhdr, .den,
 * none, or raw with a layout from the next bytes), so the readers that
 * choose by name are reached too.  A header that opens is read as a
 * whole when it is small (the data path with its own checks).
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <unistd.h>

#include "fuzz.h"
#include "vp.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static const char *ext[] = { ".nrrd", ".nhdr", ".den", "", ".nii",
                                 ".mha", ".mhd", ".raw" };
    char path[128], link[64], err[2400];
    vp_volfile vf;
    int fd, kind, rc;

    if (size < 1)
        return 0;
    kind = data[0] & 7;
    fd = memfd_create("fuzzvol", MFD_CLOEXEC);
    if (fd < 0)
        return 0;
    if (size > 1 && write(fd, data + 1, size - 1) != (ssize_t)(size - 1)) {
        close(fd);
        return 0;
    }
    /* the readers see a name with the extension, through a symlink */
    snprintf(link, sizeof link, "/proc/self/fd/%d", fd);
    snprintf(path, sizeof path, "/tmp/fuzzvol.%d%s", (int)getpid(),
             ext[kind]);
    unlink(path);
    if (symlink(link, path) != 0) {
        close(fd);
        return 0;
    }
    if (kind == 7) {
        size_t dim[3];
        int i;
        for (i = 0; i < 3; i++)
            dim[i] = size > (size_t)(2 + i) ? (size_t)data[1 + i] + 1 : 1;
        rc = vp_volfile_raw(&vf, path, dim,
                            size > 4 ? data[4] % VP_FTYPE_COUNT : 1,
                            size > 5 ? data[5] & 1 : 0,
                            size > 6 ? (uint64_t)data[6] << (data[6] & 63)
                                     : 0, err, sizeof err);
    } else {
        rc = vp_volfile_open(&vf, path, err, sizeof err);
    }
    if (rc == 0) {
        size_t lo[3] = { 0, 0, 0 };
        size_t n = vf.dim[0] * vf.dim[1] * vf.dim[2];
        size_t bytes = n * vp_type_size(vf.type);
        if (bytes > 0 && bytes <= ((size_t)1 << 22)) {
            void *v = malloc(bytes);
            if (v)
                vp_volfile_read(&vf, lo, vf.dim, v, err, sizeof err);
            free(v);
        }
    } else if (err[0] == '\0') {
        abort();                /* every refusal says why */
    }
    unlink(path);
    close(fd);
    return 0;
}
