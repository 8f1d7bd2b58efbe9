/*
 * outfile.h: output files that are safe to write in a shared directory.
 * Used by png_out.c for every frame, and by the master and vprender for
 * their '-o' patterns and output directories.
 *
 *   - A regular (or missing) output is written to a temporary file in
 *     its own directory, made by exclusive creation (O_CREAT | O_EXCL |
 *     O_NOFOLLOW) under an unpredictable name, and renamed over the
 *     output when complete: readers never see half a frame, and a
 *     symbolic link planted under any name is never followed.
 *   - A character device or a FIFO at the output path (or a symbolic
 *     link to one, such as /dev/stdout on a pipe) is written in place
 *     and never replaced; a FIFO without a reader is an error, not a
 *     hang.  Sockets, block devices, directories and symbolic links to
 *     regular files are refused.
 *   - Temporary files are registered so a signal handler can remove
 *     them (outfile_remove_temps is async-signal-safe).
 *
 * Library code: returns 0 or -1 with a message naming the output (never
 * the temporary file); never prints or exits.
 */
#ifndef OUTFILE_H
#define OUTFILE_H

#include <stddef.h>
#include <stdio.h>

typedef struct outfile {
    char path[4096];        /* the output as named */
    char tmp[4200];         /* temporary name; "" when written in place */
    int slot;               /* registry slot of tmp, -1 */
} outfile;

/* Open PATH for writing as above; *f gets a stream the caller writes
 * and then passes to outfile_commit or outfile_abort (which close it).
 * Returns 0 or -1 with err. */
int outfile_open(outfile *of, FILE **f, const char *path, char *err,
                 size_t errlen);
/* Close f and make the output appear (rename); 0 or -1 with err (the
 * temporary file is removed then). */
int outfile_commit(outfile *of, FILE *f, char *err, size_t errlen);
/* Close f (may be NULL) and remove the temporary file. */
void outfile_abort(outfile *of, FILE *f);

/* Remove every temporary file still registered.  Async-signal-safe: a
 * handler for SIGINT, SIGTERM, SIGHUP or SIGQUIT calls it before it
 * re-raises the signal. */
void outfile_remove_temps(void);

/* Check an output pattern: at most one integer conversion ('%d' or
 * '%i' with optional '0'/'-' flags and a width up to 3 digits), '%%'
 * for a percent sign, no other conversion.  *nconv gets 0 or 1.
 * Returns 0 or -1 with err ("bad value for '-o': ..."). */
int outfile_pattern_check(const char *pattern, int *nconv, char *err,
                          size_t errlen);
/* Expand a checked pattern with index into out (no printf on the
 * user's text); 0, or -1 when out is too small or the pattern bad. */
int outfile_pattern_format(char *out, size_t len, const char *pattern,
                           int index);

/* Make sure the directory PATH is written into exists: creates the
 * missing directories (as mkdir -p, mode 0777 less the umask).  0 or -1
 * with err naming the output and the directory. */
int outfile_dir_prepare(const char *path, char *err, size_t errlen);

#endif
