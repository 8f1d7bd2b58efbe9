/*
 * timing.c: the timing CSV (timing.h).
 */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "timing.h"
#include "vp.h"

FILE *timing_open(const char *path, char *err, size_t errlen)
{
    FILE *f = fopen(path, "w");

    if (f == NULL) {
        snprintf(err, errlen, "cannot write '%s': %s", path,
                 strerror(errno));
        return NULL;
    }
    if (fprintf(f, "frame,pes,setup_ms,render_ms,composite_ms,collect_ms,"
                "write_ms,total_ms,composite_bytes,collect_bytes,imbalance,"
                "pe_render_ms,classify_ms,shade_ms,vp_composite_ms,warp_ms,"
                "nonempty_voxels,bytes_per_voxel,effects,rebuilt,write_cpu_ms,"
                "main_cpu_ms,pe0_serial_ms\n") < 0
        || fflush(f) != 0) {
        snprintf(err, errlen, "cannot write '%s': %s", path,
                 strerror(errno));
        fclose(f);
        return NULL;
    }
    return f;
}

int timing_write(FILE *f, const timing_row *r)
{
    char fx[128], built[128], pes[2048];
    size_t l = 0;
    int i;

    pes[0] = '\0';
    for (i = 0; i < r->npe_ms && l + 24 < sizeof pes; i++)
        l += (size_t)snprintf(pes + l, sizeof pes - l, "%s%.3f",
                              i ? " " : "", r->pe_ms[i]);

    vp_effects_names(r->effects, fx, sizeof fx);
    vp_built_names(r->rebuilt, built, sizeof built);
    if (fprintf(f, "%d,%d,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%llu,%llu,%.4f,%s,"
                "%.3f,%.3f,%.3f,%.3f,%llu,%.3f,%s,%s,%.3f,%.3f,%.3f\n", r->frame,
                r->pes,
                r->setup_ms, r->render_ms, r->composite_ms, r->collect_ms,
                r->write_ms, r->total_ms,
                (unsigned long long)r->composite_bytes,
                (unsigned long long)r->collect_bytes, r->imbalance, pes,
                r->classify_ms, r->shade_ms, r->vp_composite_ms, r->warp_ms,
                (unsigned long long)r->nonempty_voxels, r->bytes_per_voxel,
                fx, built, r->write_cpu_ms, r->main_cpu_ms,
                r->pe0_serial_ms) < 0)
        return -1;
    return fflush(f) != 0 ? -1 : 0;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

double timing_median(double *v, size_t n)
{
    qsort(v, n, sizeof *v, cmp_double);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}
