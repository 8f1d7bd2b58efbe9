/*
 * fuzz_scene.c: the scene parser (common/scene.c) on arbitrary text, as
 * it arrives from a scene file or standard input: the bytes are cut
 * into lines by scene_read_line (over-long lines, NUL bytes) and fed to
 * scene_feed one by one, through renders and quits, with a shadow copy
 * checking that a refused line leaves the scene as it was.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fuzz.h"
#include "scene.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static scene s, before;
    char line[8192];
    FILE *f;
    int lineno = 0, rc;

    f = fmemopen((void *)data, size ? size : 1, "rb");
    if (f == NULL)
        return 0;
    if (size == 0) {
        fclose(f);
        return 0;
    }
    scene_init(&s);
    scene_set_dir(&s, "/nonexistent-fuzz-dir");
    while ((rc = scene_read_line(&s, f, "fuzz", lineno + 1, line,
                                 sizeof line)) != 0) {
        lineno++;
        if (rc < 0)
            continue;
        memcpy(&before, &s, sizeof s);
        rc = scene_feed(&s, "fuzz", lineno, line);
        if (rc < 0) {
            /* a refused line changes nothing but the message */
            memcpy(before.err, s.err, sizeof s.err);
            if (memcmp(&before, &s, sizeof s) != 0)
                abort();
            continue;
        }
        if (rc == SCENE_RENDER)
            scene_rendered(&s);
        if (rc == SCENE_QUIT)
            break;
    }
    fclose(f);
    return 0;
}
