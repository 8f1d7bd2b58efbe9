/*
 * vp_matrix.c: the view-matrix helpers shared by the scene parser, tests
 * and benchmarks (row-major 4x4, world -> eye; see vp.h).
 */
#include <math.h>
#include <string.h>

#include "vp.h"

void vp_view_identity(double m[16])
{
    int i;
    for (i = 0; i < 16; i++)
        m[i] = (i % 5 == 0) ? 1.0 : 0.0;
}

void vp_view_rotate(double m[16], int axis, double deg)
{
    double r[16], t[16], a = deg * (M_PI / 180.0), c = cos(a), s = sin(a);
    int u = (axis + 1) % 3, v = (axis + 2) % 3, i, j, k;

    /* exact values at multiples of 90 degrees keep axis-aligned views
     * exactly axis-aligned */
    if (fmod(deg, 90.0) == 0.0) {
        static const double cs[4][2] = {{1, 0}, {0, 1}, {-1, 0}, {0, -1}};
        long q = ((long)(deg / 90.0) % 4 + 4) % 4;
        c = cs[q][0];
        s = cs[q][1];
    }
    vp_view_identity(r);
    r[4 * u + u] = c;
    r[4 * u + v] = -s;
    r[4 * v + u] = s;
    r[4 * v + v] = c;
    /* m = r * m: the new rotation acts after the ones already in m */
    for (i = 0; i < 4; i++)
        for (j = 0; j < 4; j++) {
            double sum = 0;
            for (k = 0; k < 4; k++)
                sum += r[4 * i + k] * m[4 * k + j];
            t[4 * i + j] = sum;
        }
    memcpy(m, t, sizeof t);
}

void vp_volfile_xform(const vp_volfile *vf, double m[12])
{
    /* world = origin + sum_a index_a * spacing_a * dir_a */
    for (int r = 0; r < 3; r++) {
        for (int a = 0; a < 3; a++)
            m[r * 4 + a] = vf->spacing[a] * vf->dir[a][r];
        m[r * 4 + 3] = vf->origin[r];
    }
    if (vf->space == VP_SPACE_LPS) {
        /* LPS -> display (left, superior, anterior): rows (x, z, -y) */
        double t[12];
        memcpy(t, m, sizeof t);
        for (int c = 0; c < 4; c++) {
            m[0 * 4 + c] = t[0 * 4 + c];
            m[1 * 4 + c] = t[2 * 4 + c];
            m[2 * 4 + c] = -t[1 * 4 + c] + 0.0;
        }
    }
}
