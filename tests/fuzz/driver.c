/*
 * driver.c: runs a fuzz harness over files, without libFuzzer, so the
 * seed corpus and every crash found stay regression tests of a plain
 * gcc build ('make check').  Prints TAP: one line per file, ok when the
 * harness returned (a crash or sanitizer report ends the process and
 * the runner counts the missing plan as a failure).
 *
 *   fuzz_NAME_run FILE...
 */
#include <stdio.h>
#include <stdlib.h>

#include "fuzz.h"

int main(int argc, char **argv)
{
    int i, bad = 0;

    for (i = 1; i < argc; i++) {
        FILE *f = fopen(argv[i], "rb");
        unsigned char *buf = NULL;
        long n = -1;

        if (f && fseek(f, 0, SEEK_END) == 0 && (n = ftell(f)) >= 0
            && fseek(f, 0, SEEK_SET) == 0) {
            buf = malloc((size_t)n + 1);
            if (buf && fread(buf, 1, (size_t)n, f) != (size_t)n)
                n = -1;
        }
        if (f)
            fclose(f);
        if (buf == NULL || n < 0) {
            printf("not ok %d - %s: cannot read\n", i, argv[i]);
            bad++;
        } else {
            LLVMFuzzerTestOneInput(buf, (size_t)n);
            printf("ok %d - %s (%ld bytes)\n", i, argv[i], n);
        }
        free(buf);
        fflush(stdout);
    }
    printf("1..%d\n", argc - 1);
    return bad != 0;
}
