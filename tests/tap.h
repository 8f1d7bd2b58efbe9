/*
 * tap.h: a tiny TAP layer for the unit tests (in the spirit of Redis's
 * testhelp.h).  Each check prints "ok N - name" or "not ok N - name"; the
 * runner (tests/run.sh) counts them.  A test binary ends with
 * tap_done(), which returns the exit status (non-zero if any failed).
 */
#ifndef TAP_H
#define TAP_H

#include <stdio.h>
#include <stdarg.h>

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

static inline int tap_done(void)
{
    printf("1..%d\n", tap_n);
    return tap_fail ? 1 : 0;
}

#endif
