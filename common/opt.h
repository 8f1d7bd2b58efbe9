/*
 * opt.h: the command-line parser of the programs (bin/master and
 * bin/vprender), driven by each program's table of options.
 *
 * GNU style: "--name VALUE" and "--name=VALUE" for long options, "-n 4"
 * and "-n4" for short ones; "--" ends the options, "-" is a word (the
 * scene on standard input).  A flag given "=VALUE" is an error, so is an
 * empty value.  OPT_ACTION options (--help, --version, vprender's tools)
 * are not stored but handed back with their arguments (their count in
 * min); the first may come after '=' ("--compare=A.png B.png").
 *
 * Library code: errors come back as text in err ("bad value for '-n':
 * 'x' (expected an integer 1..256)"), never printed.
 */
#ifndef PVR_OPT_H
#define PVR_OPT_H

#include <stddef.h>

enum opt_type {
    OPT_FLAG,       /* int field set to 1 */
    OPT_INT,        /* int field, min..max */
    OPT_STR,        /* const char * field, not empty */
    OPT_LIST,       /* opt_strlist field, repeatable */
    OPT_ACTION      /* handed back with min arguments, not stored */
};

#define OPT_LIST_MAX 64
#define OPT_ACTION_MAX 3

typedef struct opt_strlist {
    const char *v[OPT_LIST_MAX];
    int n;
} opt_strlist;

typedef struct opt_def {
    const char *name;       /* "-n", "--timing" */
    int type;               /* enum opt_type */
    long min, max;          /* OPT_INT: range; OPT_ACTION: min = argc */
    const char *def;        /* the default as text, for --help */
    const char *arg;        /* the value's name, for --help (NULL: none) */
    size_t off;             /* offset of the field in the values struct */
    const char *help;
} opt_def;

enum {
    OPT_END = 0,            /* no more arguments */
    OPT_WORD,               /* a word that is not an option: *word */
    OPT_SET,                /* an option stored into the values */
    OPT_DO                  /* an OPT_ACTION: *hit, args[0..min-1] */
};

typedef struct opt_parser {
    int argc;
    char **argv;
    int i;                  /* next argument */
    int words_only;         /* after "--" */
} opt_parser;

void opt_begin(opt_parser *p, int argc, char **argv);

/* The next argument: stores an option's value into vals (the struct the
 * offsets refer to), or hands back a word or an action.  Returns one of
 * the enum above, or -1 with err set. */
int opt_next(opt_parser *p, const opt_def *defs, size_t ndefs, void *vals,
             const opt_def **hit, const char **word,
             const char *args[OPT_ACTION_MAX], char *err, size_t errlen);

/* One line of --help for d (no newline): "  --timing FILE.csv  text
 * (default ...)". */
void opt_help_line(const opt_def *d, char *out, size_t len);

/* "PROG (pvr) VERSION" for --version (PROG: the name the program was
 * run by, pvr-master installed, master in the build tree). */
void opt_version_line(const char *prog, char *out, size_t len);

#endif
