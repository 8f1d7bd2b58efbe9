/*
 * test_opt.c: common/opt.h, the command-line parser of master and
 * vprender: "--name VALUE" and "--name=VALUE" give the same values,
 * "-n4" as "-n 4", "--" ends the options, ranges, empty values and
 * values given to flags are refused with the option's name, actions
 * come back with their arguments, --version names the version.
 */
#include <stddef.h>
#include <stdio.h>
#include <string.h>

#include "opt.h"
#include "tap.h"
#include "version.h"

struct vals {
    int n, flag;
    const char *str;
    opt_strlist list;
};

static const opt_def defs[] = {
    { "-n", OPT_INT, 1, 256, "2", "P", offsetof(struct vals, n), "count" },
    { "--flag", OPT_FLAG, 0, 1, "off", NULL, offsetof(struct vals, flag),
      "a flag" },
    { "--timing", OPT_STR, 0, 0, "none", "FILE.csv",
      offsetof(struct vals, str), "a file" },
    { "--host", OPT_LIST, 0, 0, "none", "NAME",
      offsetof(struct vals, list), "repeatable" },
    { "--compare", OPT_ACTION, 2, 0, "", "A B", 0, "two words" },
    { "--version", OPT_ACTION, 0, 0, "", NULL, 0, "version" },
};
#define NDEFS (sizeof defs / sizeof defs[0])

/* Parse argv (NULL-terminated after the program name); returns the
 * number of words, -1 on the first error (in err), or 100 + the index of
 * an action in defs (its arguments in args). */
static int parse(const char **av, struct vals *v, const char **words,
                 const char *args[OPT_ACTION_MAX], char *err, size_t len)
{
    opt_parser p;
    const opt_def *hit = NULL;
    const char *w = NULL;
    int argc = 0, nw = 0, rc;

    while (av[argc])
        argc++;
    memset(v, 0, sizeof *v);
    opt_begin(&p, argc, (char **)av);
    while ((rc = opt_next(&p, defs, NDEFS, v, &hit, &w, args, err, len))
           != OPT_END) {
        if (rc < 0)
            return -1;
        if (rc == OPT_WORD)
            words[nw++] = w;
        if (rc == OPT_DO)
            return 100 + (int)(hit - defs);
    }
    return nw;
}

static void check_forms(void)
{
    const char *a1[] = { "p", "-n", "4", "--timing", "t.csv", "--flag",
                         "s.scene", NULL };
    const char *a2[] = { "p", "-n4", "--timing=t.csv", "--flag", "s.scene",
                         NULL };
    const char *a3[] = { "p", "--host=a", "--host", "b ep=/x", "-", NULL };
    const char *a4[] = { "p", "--", "--flag", "-n", NULL };
    const char *w[8], *args[OPT_ACTION_MAX];
    char err[400] = "";
    struct vals v1, v2, v3;
    int n1 = parse(a1, &v1, w, args, err, sizeof err);
    int n2 = parse(a2, &v2, w + 4, args, err, sizeof err);

    tap_ok(n1 == 1 && n2 == 1 && v1.n == 4 && v2.n == 4 && v1.flag
           && v2.flag && !strcmp(v1.str, "t.csv") && !strcmp(v2.str, "t.csv")
           && !strcmp(w[0], "s.scene") && !strcmp(w[4], "s.scene"),
           "'--timing t.csv -n 4' and '--timing=t.csv -n4' give the same "
           "values (n %d %d, timing %s %s)", v1.n, v2.n, v1.str, v2.str);
    tap_ok(parse(a3, &v3, w, args, err, sizeof err) == 1 && v3.list.n == 2
           && !strcmp(v3.list.v[0], "a") && !strcmp(v3.list.v[1], "b ep=/x")
           && !strcmp(w[0], "-"),
           "a repeatable option in both forms; '-' is a word");
    tap_ok(parse(a4, &v3, w, args, err, sizeof err) == 2 && !v3.flag
           && !strcmp(w[0], "--flag") && !strcmp(w[1], "-n"),
           "'--' ends the options: what follows are words");
}

static void check_errors(void)
{
    static const struct {
        const char *a, *b, *want;
    } c[] = {
        { "-n", "0", "bad value for '-n': '0' (expected an integer 1..256)" },
        { "-n=4", NULL, "bad value for '-n': '=4'" },
        { "-n4x", NULL, "bad value for '-n': '4x'" },
        { "-n", NULL, "option '-n' needs a value (P)" },
        { "--timing=", NULL, "bad value for '--timing': '' (expected FILE.csv)" },
        { "--timing", "", "bad value for '--timing': ''" },
        { "--flag=1", NULL, "option '--flag' takes no value (given '1')" },
        { "--version=2", NULL, "option '--version' takes no value" },
        { "--fla", NULL, "unknown option '--fla'" },
        { "--timingx=a", NULL, "unknown option '--timingx=a'" },
        { "-x", NULL, "unknown option '-x'" },
        { "--compare", "a", "option '--compare' needs A B" },
    };
    size_t i;

    for (i = 0; i < sizeof c / sizeof c[0]; i++) {
        const char *av[] = { "p", c[i].a, c[i].b, NULL };
        const char *w[4], *args[OPT_ACTION_MAX];
        char err[400] = "";
        struct vals v;
        int rc = parse(av, &v, w, args, err, sizeof err);
        tap_ok(rc == -1 && strstr(err, c[i].want) != NULL,
               "'%s%s%s' refused: %s", c[i].a, c[i].b ? " " : "",
               c[i].b ? c[i].b : "", err);
    }
}

static void check_actions(void)
{
    const char *a1[] = { "p", "-n", "3", "--compare", "x.png", "y.png",
                         "ignored", NULL };
    const char *a2[] = { "p", "--compare=x.png", "y.png", NULL };
    const char *w[4], *args[OPT_ACTION_MAX];
    char err[400] = "", line[400];
    struct vals v;

    tap_ok(parse(a1, &v, w, args, err, sizeof err) == 104 && v.n == 3
           && !strcmp(args[0], "x.png") && !strcmp(args[1], "y.png"),
           "an action comes back with its two arguments");
    tap_ok(parse(a2, &v, w, args, err, sizeof err) == 104
           && !strcmp(args[0], "x.png") && !strcmp(args[1], "y.png"),
           "an action's first argument may follow '='");
    opt_version_line("master", line, sizeof line);
    tap_ok(!strcmp(line, "master (pvr) " PVR_VERSION),
           "version line: '%s'", line);
    opt_help_line(&defs[0], line, sizeof line);
    tap_ok(strstr(line, "-n P") && strstr(line, "(1..256, default 2)"),
           "help line names the value and the range: '%s'", line);
}

int main(void)
{
    check_forms();
    check_errors();
    check_actions();
    return tap_done();
}
