/*
 * vp_names.c: names of the effect and rebuilt-structure bits of vp_stats,
 * for statistics lines and timing CSV columns.
 */
#include <stdio.h>
#include <string.h>

#include "vp.h"

static void join(char *buf, size_t len, unsigned bits, const char *const *names,
                 int n)
{
    size_t used = 0;
    int i;
    if (len == 0)
        return;
    buf[0] = '\0';
    for (i = 0; i < n; i++) {
        int k;
        if (!(bits & (1u << i)))
            continue;
        k = snprintf(buf + used, len - used, "%s%s", used ? "+" : "",
                     names[i]);
        if (k < 0 || (size_t)k >= len - used)
            return;
        used += (size_t)k;
    }
    if (used == 0)
        snprintf(buf, len, "none");
}

void vp_effects_names(unsigned effects, char *buf, size_t len)
{
    static const char *const names[] = {"gradient-opacity", "shading",
                                        "specular", "color", "depthcue"};
    join(buf, len, effects, names, 5);
}

void vp_built_names(unsigned rebuilt, char *buf, size_t len)
{
    static const char *const names[] = {"gradient", "normals", "classified",
                                        "octree", "shade-table"};
    join(buf, len, rebuilt, names, 5);
}
