/*
 * opt.c: the command-line parser (opt.h).  One table per program gives
 * each option's name, type, range and help; this file parses both
 * "--name VALUE" and "--name=VALUE" the same way for every program.
 */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "opt.h"
#include "version.h"

void opt_begin(opt_parser *p, int argc, char **argv)
{
    p->argc = argc;
    p->argv = argv;
    p->i = 1;
    p->words_only = 0;
}

/* The entry named by a (up to '=' for a long option, the first two
 * characters for a short one); *inline_val is what follows, or NULL. */
static const opt_def *lookup(const char *a, const opt_def *defs,
                             size_t ndefs, const char **inline_val)
{
    size_t k, n;

    *inline_val = NULL;
    if (a[1] == '-') {
        const char *eq = strchr(a, '=');
        n = eq ? (size_t)(eq - a) : strlen(a);
        for (k = 0; k < ndefs; k++)
            if (strlen(defs[k].name) == n && !strncmp(a, defs[k].name, n)) {
                *inline_val = eq ? eq + 1 : NULL;
                return &defs[k];
            }
        return NULL;
    }
    for (k = 0; k < ndefs; k++) {
        const char *nm = defs[k].name;
        if (nm[1] == '-' || nm[1] != a[1])
            continue;
        if (strlen(nm) == strlen(a))
            return &defs[k];
        if (defs[k].type != OPT_FLAG && defs[k].type != OPT_ACTION
            && nm[2] == '\0') {
            *inline_val = a + 2;        /* "-n4" */
            return &defs[k];
        }
    }
    return NULL;
}

int opt_next(opt_parser *p, const opt_def *defs, size_t ndefs, void *vals,
             const opt_def **hit, const char **word,
             const char *args[OPT_ACTION_MAX], char *err, size_t errlen)
{
    const char *a, *val;
    const opt_def *d;
    char *field;

    if (p->i >= p->argc)
        return OPT_END;
    a = p->argv[p->i++];
    if (!p->words_only && strcmp(a, "--") == 0) {
        p->words_only = 1;
        if (p->i >= p->argc)
            return OPT_END;
        a = p->argv[p->i++];
    }
    if (p->words_only || a[0] != '-' || a[1] == '\0') {
        *word = a;
        return OPT_WORD;
    }
    d = lookup(a, defs, ndefs, &val);
    if (d == NULL) {
        snprintf(err, errlen, "unknown option '%s'", a);
        return -1;
    }
    *hit = d;
    field = (char *)vals + d->off;
    if (d->type == OPT_FLAG) {
        if (val) {
            snprintf(err, errlen, "option '%s' takes no value (given "
                     "'%s')", d->name, val);
            return -1;
        }
        *(int *)field = 1;
        return OPT_SET;
    }
    if (d->type == OPT_ACTION) {
        int k, n = (int)d->min;
        if (val && n == 0) {
            snprintf(err, errlen, "option '%s' takes no value (given "
                     "'%s')", d->name, val);
            return -1;
        }
        for (k = 0; k < n && k < OPT_ACTION_MAX; k++) {
            if (k == 0 && val) {
                args[0] = val;
                continue;
            }
            if (p->i >= p->argc) {
                snprintf(err, errlen, "option '%s' needs %s", d->name,
                         d->arg);
                return -1;
            }
            args[k] = p->argv[p->i++];
        }
        return OPT_DO;
    }
    if (val == NULL) {
        if (p->i >= p->argc) {
            snprintf(err, errlen, "option '%s' needs a value (%s)", d->name,
                     d->arg);
            return -1;
        }
        val = p->argv[p->i++];
    }
    if (val[0] == '\0') {
        snprintf(err, errlen, "bad value for '%s': '' (expected %s)",
                 d->name, d->arg);
        return -1;
    }
    if (d->type == OPT_STR) {
        *(const char **)field = val;
    } else if (d->type == OPT_LIST) {
        opt_strlist *l = (opt_strlist *)field;
        if (l->n >= OPT_LIST_MAX) {
            snprintf(err, errlen, "too many '%s' options (at most %d)",
                     d->name, OPT_LIST_MAX);
            return -1;
        }
        l->v[l->n++] = val;
    } else {
        char *end;
        long v;
        errno = 0;
        v = strtol(val, &end, 10);
        if (errno || end == val || *end || v < d->min || v > d->max) {
            snprintf(err, errlen, "bad value for '%s': '%s' (expected an "
                     "integer %ld..%ld)", d->name, val, d->min, d->max);
            return -1;
        }
        *(int *)field = (int)v;
    }
    return OPT_SET;
}

void opt_help_line(const opt_def *d, char *out, size_t len)
{
    char lhs[48];
    int n;

    snprintf(lhs, sizeof lhs, "%s%s%s", d->name, d->arg ? " " : "",
             d->arg ? d->arg : "");
    n = snprintf(out, len, "  %-20s %s", lhs, d->help);
    if (n < 0 || (size_t)n >= len)
        return;
    if (d->type == OPT_INT)
        snprintf(out + n, len - (size_t)n, " (%ld..%ld, default %s)",
                 d->min, d->max, d->def);
    else if (d->def && d->def[0] && strcmp(d->def, "off") != 0)
        snprintf(out + n, len - (size_t)n, " (default %s)", d->def);
}

void opt_version_line(const char *prog, char *out, size_t len)
{
    snprintf(out, len, "%s (pvr) %s", prog, PVR_VERSION);
}
