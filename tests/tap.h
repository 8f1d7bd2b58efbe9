/*
 * tap.h: a tiny TAP layer for the unit tests (in the spirit of Redis's
 * testhelp.h).  Each check prints "ok N - name" or "not ok N - name"; the
 * runner (tests/run.sh) counts them.  A test binary ends with
 * tap_done(), which returns the exit status (non-zero if any failed).
 */
#ifndef TAP_H
#define TAP_H

#include <errno.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int tap_n, tap_fail, tap_skip;

/* Report one check; fmt names it.  Returns cond so callers can react. */
static inline int tap_ok(int cond, const char *fmt, ...)
{
    va_list ap;
    tap_n++;
    if (!cond)
        tap_fail++;
    printf("%sok %d - ", cond ? "" : "not ", tap_n);
    va_start(ap, fmt);
    vprintf(fmt, ap);
    va_end(ap);
    printf("\n");
    fflush(stdout);
    return cond;
}

/* Report a check that could not run, with the reason. */
static inline void tap_skip_one(const char *why, const char *name)
{
    tap_n++;
    tap_skip++;
    printf("ok %d - %s # SKIP %s\n", tap_n, name, why);
    fflush(stdout);
}

/* Free-form diagnostic line (TAP comment). */
static inline void tap_diag(const char *fmt, ...)
{
    va_list ap;
    printf("# ");
    va_start(ap, fmt);
    vprintf(fmt, ap);
    va_end(ap);
    printf("\n");
    fflush(stdout);
}

/* A private directory for the test's files, /tmp/NAME.XXXXXX, removed
 * with everything in it when the test exits.  NULL (a failed check says
 * why) when it cannot be made. */
static char tap_dir[64];

static inline void tap_tmpdir_remove(void)
{
    char cmd[100];
    /* only the directory this process made under /tmp */
    if (strncmp(tap_dir, "/tmp/", 5) != 0 || strchr(tap_dir, '\''))
        return;
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", tap_dir);
    if (system(cmd) != 0)
        tap_diag("could not remove %s", tap_dir);
    tap_dir[0] = '\0';
}

static inline const char *tap_tmpdir(const char *name)
{
    if (tap_dir[0])
        return tap_dir;
    snprintf(tap_dir, sizeof tap_dir, "/tmp/%s.XXXXXX", name);
    if (!mkdtemp(tap_dir)) {
        tap_ok(0, "cannot make %s: %s", tap_dir, strerror(errno));
        tap_dir[0] = '\0';
        return NULL;
    }
    atexit(tap_tmpdir_remove);
    return tap_dir;
}

static inline int tap_done(void)
{
    printf("1..%d\n", tap_n);
    return tap_fail ? 1 : 0;
}

#endif
