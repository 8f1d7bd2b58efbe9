/*
 * test_outfile.c: common/outfile.h: the one output-pattern check of the
 * master and vprender, pattern expansion without printf on user text,
 * temporary files (exclusive, in the output's directory, unpredictable,
 * removed by outfile_remove_temps as a signal handler would), links and
 * non-regular outputs refused or written in place, output directories.
 */
#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "outfile.h"
#include "tap.h"

static void check_patterns(void)
{
    static const struct {
        const char *pat;
        int ok, nconv;
    } c[] = {
        { "frame%04d.png", 1, 1 }, { "f%d%%.png", 1, 1 },
        { "plain.png", 1, 0 },     { "100%%.png", 1, 0 },
        { "f%-3i.png", 1, 1 },     { "d%d/f.png", 1, 1 },
        { "f%n.png", 0, 0 },       { "f%s.png", 0, 0 },
        { "f%d%d.png", 0, 0 },     { "f%", 0, 0 },
        { "f%5.2f", 0, 0 },        { "f%*d", 0, 0 },
        { "f%1000d", 0, 0 },       { "f%ld", 0, 0 },
        { "", 0, 0 },
    };
    size_t i;

    for (i = 0; i < sizeof c / sizeof c[0]; i++) {
        char err[400] = "";
        int n = -1, rc = outfile_pattern_check(c[i].pat, &n, err, sizeof err);
        tap_ok(c[i].ok ? rc == 0 && n == c[i].nconv
                       : rc < 0 && strstr(err, "bad value for '-o'"),
               "pattern '%s' %s (%s)", c[i].pat,
               c[i].ok ? "accepted" : "refused", err[0] ? err : "-");
    }
}

static void check_format(void)
{
    char out[64];
    tap_ok(outfile_pattern_format(out, sizeof out, "f%04d.png", 7) == 0
           && strcmp(out, "f0007.png") == 0, "f%%04d.png, 7 -> '%s'", out);
    tap_ok(outfile_pattern_format(out, sizeof out, "f%d%%.png", 3) == 0
           && strcmp(out, "f3%.png") == 0, "f%%d%%%%.png, 3 -> '%s'", out);
    tap_ok(outfile_pattern_format(out, sizeof out, "a%%b", 3) == 0
           && strcmp(out, "a%b") == 0, "a%%%%b -> '%s'", out);
    tap_ok(outfile_pattern_format(out, 6, "f%04d.png", 7) < 0,
           "a name longer than the buffer is refused");
}

static void check_temps(const char *dir)
{
    char path[600], t1[4200], err[600];
    outfile a, b;
    FILE *fa, *fb;
    struct stat st;

    snprintf(path, sizeof path, "%s/out.png", dir);
    tap_ok(outfile_open(&a, &fa, path, err, sizeof err) == 0
           && outfile_open(&b, &fb, path, err, sizeof err) == 0,
           "two writers of one output open at once (%s)", err);
    snprintf(t1, sizeof t1, "%s", a.tmp);
    tap_ok(strncmp(a.tmp, dir, strlen(dir)) == 0 && a.tmp[strlen(dir)] == '/'
           && a.tmp[strlen(dir) + 1] == '.' && strcmp(a.tmp, b.tmp) != 0
           && strchr(a.tmp + strlen(dir) + 1, '/') == NULL,
           "temporary names are hidden, in the output's directory and "
           "differ ('%s', '%s')", a.tmp, b.tmp);
    tap_ok(lstat(a.tmp, &st) == 0 && S_ISREG(st.st_mode),
           "the temporary file exists while written");
    outfile_remove_temps();
    tap_ok(lstat(t1, &st) != 0 && errno == ENOENT && lstat(b.tmp, &st) != 0,
           "outfile_remove_temps removes both (as a signal handler)");
    outfile_abort(&a, fa);
    outfile_abort(&b, fb);

    tap_ok(outfile_open(&a, &fa, path, err, sizeof err) == 0
           && fputs("frame", fa) >= 0
           && outfile_commit(&a, fa, err, sizeof err) == 0
           && stat(path, &st) == 0 && st.st_size == 5,
           "commit renames the finished file into place (%s)", err);
    snprintf(path, sizeof path, "%s/nodir/out.png", dir);
    tap_ok(outfile_open(&a, &fa, path, err, sizeof err) < 0
           && strstr(err, "cannot write '") && !strstr(err, ".tmp"),
           "an error names the output, not the temporary file: %s", err);
}

static void check_kinds(const char *dir)
{
    char path[600], target[600], err[600];
    outfile o;
    FILE *f;

    snprintf(target, sizeof target, "%s/target", dir);
    snprintf(path, sizeof path, "%s/link.png", dir);
    f = fopen(target, "w");
    if (f)
        fclose(f);
    if (symlink(target, path) != 0)
        tap_diag("symlink: %s", strerror(errno));
    tap_ok(outfile_open(&o, &f, path, err, sizeof err) < 0
           && strstr(err, "symbolic link"), "a link to a file is refused: "
           "%s", err);
    snprintf(path, sizeof path, "%s/dangling.png", dir);
    if (symlink("/nonexistent/x", path) != 0)
        tap_diag("symlink: %s", strerror(errno));
    tap_ok(outfile_open(&o, &f, path, err, sizeof err) < 0
           && strstr(err, "symbolic link"), "a dangling link is refused: "
           "%s", err);
    snprintf(path, sizeof path, "%s/fifo", dir);
    if (mkfifo(path, 0600) != 0)
        tap_diag("mkfifo: %s", strerror(errno));
    tap_ok(outfile_open(&o, &f, path, err, sizeof err) < 0
           && strstr(err, "nothing reads from it"),
           "a FIFO without a reader fails at once: %s", err);
    tap_ok(outfile_open(&o, &f, "/dev/null", err, sizeof err) == 0
           && o.tmp[0] == '\0' && outfile_commit(&o, f, err, sizeof err) == 0,
           "/dev/null is written in place (%s)", err);
}

static void check_dirs(const char *dir)
{
    char path[600], err[600];
    struct stat st;

    snprintf(path, sizeof path, "%s/a/b/c/f.png", dir);
    tap_ok(outfile_dir_prepare(path, err, sizeof err) == 0, "mkdir -p for "
           "an output (%s)", err);
    snprintf(path, sizeof path, "%s/a/b/c", dir);
    tap_ok(stat(path, &st) == 0 && S_ISDIR(st.st_mode), "a/b/c exists");
    snprintf(path, sizeof path, "%s/target/f.png", dir);
    tap_ok(outfile_dir_prepare(path, err, sizeof err) < 0
           && strstr(err, "is not a directory"), "a file as directory is "
           "refused: %s", err);
}

int main(void)
{
    const char *dir = tap_tmpdir("test_outfile");

    if (!dir)
        return tap_done();
    check_patterns();
    check_format();
    check_temps(dir);
    check_kinds(dir);
    check_dirs(dir);
    return tap_done();
}
