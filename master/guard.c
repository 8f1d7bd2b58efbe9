/*
 * guard.c: the private virtual machine of one run, and its guard.
 *
 * By default every run of the master has its own virtual machine: a
 * fresh PVM_TMP directory (so two runs of one user never meet in
 * /tmp/pvmd.<uid>) and a pvmd started there.  Before the pvmd starts,
 * the master forks a guard: a small process in its own session, with
 * no terminal and no standard streams, that holds the read end of a
 * pipe whose only write end is the master's.  The master tells it the
 * pvmd's pid and each local PE's pid.  The pipe reaches EOF however the
 * master ends (exit, a signal, kill -9), and then the guard kills what
 * is left: the PEs (SIGKILL, which also ends a stopped one; only
 * processes that are still the pvmd's children), then the pvmd
 * (SIGTERM, then SIGKILL), and removes the directory.  The pvmd itself
 * is started by pvm_start_pvmd, which forks twice and detaches it, so a
 * parent-death signal (PR_SET_PDEATHSIG) would not reach it; the pipe
 * does.
 *
 * --join (or PVR_JOIN=1 in the environment, or being spawned from the
 * pvm console) joins the virtual machine that runs under PVM_TMP (or
 * /tmp) instead; a pvmd address file whose pvmd is gone is named.
 */
#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "master.h"

/* The pid of the pvmd whose address file is dir/pvmd.<uid>: the socket
 * it names is .../pvmtmp<pid>.0.  0 if none. */
static int pvmd_pid_in(const char *dir, char *file, size_t flen)
{
    char sock[1200];
    const char *base;
    FILE *f;
    int pid = 0;

    snprintf(file, flen, "%s/pvmd.%u", dir, (unsigned)getuid());
    f = fopen(file, "r");
    if (f == NULL)
        return 0;
    if (fgets(sock, sizeof sock, f) != NULL) {
        base = strrchr(sock, '/');
        base = base ? base + 1 : sock;
        if (sscanf(base, "pvmtmp%d.0", &pid) != 1)
            pid = 0;
    }
    fclose(f);
    return pid;
}

/* Is pid a running process named name? (not a recycled pid) */
static int proc_is(int pid, const char *name)
{
    char path[64], cm[64] = "";
    FILE *f;

    if (pid <= 0)
        return 0;
    snprintf(path, sizeof path, "/proc/%d/comm", pid);
    f = fopen(path, "r");
    if (f == NULL)
        return 0;
    if (fgets(cm, sizeof cm, f) == NULL)
        cm[0] = 0;
    fclose(f);
    cm[strcspn(cm, "\n")] = 0;
    return strcmp(cm, name) == 0;
}

static int ppid_of(int pid)
{
    char path[64], buf[512], *p;
    FILE *f;
    int ppid = 0;

    snprintf(path, sizeof path, "/proc/%d/stat", pid);
    f = fopen(path, "r");
    if (f == NULL)
        return 0;
    if (fgets(buf, sizeof buf, f) != NULL) {
        p = strrchr(buf, ')');      /* comm may hold spaces */
        if (p == NULL || sscanf(p + 1, " %*c %d", &ppid) != 1)
            ppid = 0;
    }
    fclose(f);
    return ppid;
}

static void sleep_ms(int ms)
{
    struct timespec t = { ms / 1000, (ms % 1000) * 1000000L };
    nanosleep(&t, NULL);
}

/* Wait up to ms for pid to be gone; 1 if it is. */
static int gone_within(int pid, int ms)
{
    int i;
    for (i = 0; i < ms / 20; i++) {
        if (kill(pid, 0) != 0 && errno == ESRCH)
            return 1;
        sleep_ms(20);
    }
    return kill(pid, 0) != 0 && errno == ESRCH;
}

/* Remove dir and the files a pvmd leaves in it (one level). */
static void remove_dir(const char *dir)
{
    DIR *d = opendir(dir);
    struct dirent *e;
    char p[1400];

    if (d) {
        while ((e = readdir(d)) != NULL) {
            if (strcmp(e->d_name, ".") == 0 || strcmp(e->d_name, "..") == 0)
                continue;
            snprintf(p, sizeof p, "%s/%s", dir, e->d_name);
            unlink(p);
        }
        closedir(d);
    }
    rmdir(dir);
}

/* The guard's life: read pids until EOF, then clean up. */
static void guard_run(int rfd, const char *dir)
{
    int pes[MSG_MAX_PES], npes = 0, pvmd = 0, done = 0, i;
    char buf[4096], file[1200];
    size_t have = 0;

    for (;;) {
        ssize_t k = read(rfd, buf + have, sizeof buf - 1 - have);
        char *line, *nl;
        if (k < 0 && errno == EINTR)
            continue;
        if (k <= 0)
            break;
        have += (size_t)k;
        buf[have] = '\0';
        line = buf;
        while ((nl = strchr(line, '\n')) != NULL) {
            int v;
            *nl = '\0';
            if (sscanf(line, "pe %d", &v) == 1 && npes < MSG_MAX_PES)
                pes[npes++] = v;
            else if (sscanf(line, "pvmd %d", &v) == 1)
                pvmd = v;
            else if (strcmp(line, "done") == 0)
                done = 1;
            line = nl + 1;
        }
        have = strlen(line);
        memmove(buf, line, have + 1);
    }
    if (pvmd == 0)
        pvmd = pvmd_pid_in(dir, file, sizeof file);
    /* the PEs first: a stopped one ignores the pvmd's SIGTERM */
    for (i = 0; i < npes; i++)
        if (pvmd > 0 && ppid_of(pes[i]) == pvmd)
            kill(pes[i], SIGKILL);
    if (pvmd > 0 && proc_is(pvmd, "pvmd")
        && !gone_within(pvmd, done ? 3000 : 0)) {
        kill(pvmd, SIGTERM);
        if (!gone_within(pvmd, 2000) && proc_is(pvmd, "pvmd"))
            kill(pvmd, SIGKILL);
    }
    remove_dir(dir);
}

int guard_start(master *m, char *err, size_t errlen)
{
    const char *base = getenv("PVM_TMP");
    int fds[2];
    pid_t pid;

    /* short enough for a socket path: sun_path holds 108 bytes and the
     * pvmd adds /pvmtmp<pid>.0 */
    if (base == NULL || base[0] != '/' || strlen(base) > 60)
        base = "/tmp";
    snprintf(m->vm_dir, sizeof m->vm_dir, "%s/pvr.XXXXXX", base);
    if (mkdtemp(m->vm_dir) == NULL) {
        snprintf(err, errlen, "cannot make a directory for the private "
                 "virtual machine under '%s': %s", base, strerror(errno));
        m->vm_dir[0] = '\0';
        return -1;
    }
    if (pipe2(fds, O_CLOEXEC) != 0) {
        snprintf(err, errlen, "pipe: %s", strerror(errno));
        rmdir(m->vm_dir);
        return -1;
    }
    fflush(NULL);
    pid = fork();
    if (pid < 0) {
        snprintf(err, errlen, "fork: %s", strerror(errno));
        close(fds[0]);
        close(fds[1]);
        rmdir(m->vm_dir);
        return -1;
    }
    if (pid == 0) {
        /* the guard: its own session (no terminal signals, not in the
         * master's process group), no standard streams (a pipe reading
         * the master's output must not wait for it), nothing else open */
        static const int ign[] = { SIGINT, SIGQUIT, SIGHUP, SIGTSTP,
                                   SIGTERM, SIGPIPE, SIGTTIN, SIGTTOU };
        size_t i;
        int fd;
        for (i = 0; i < sizeof ign / sizeof ign[0]; i++)
            signal(ign[i], SIG_IGN);
        setsid();
        if (fds[0] != 3) {
            dup2(fds[0], 3);
            close(fds[0]);
            fds[0] = 3;
        }
        fd = open("/dev/null", O_RDWR | O_CLOEXEC);
        if (fd >= 0) {
            dup2(fd, 0);
            dup2(fd, 1);
            dup2(fd, 2);
        }
        closefrom(4);
        guard_run(fds[0], m->vm_dir);
        _exit(0);
    }
    close(fds[0]);
    m->guard_fd = fds[1];
    m->guard_pid = pid;
    setenv("PVM_TMP", m->vm_dir, 1);
    return 0;
}

/* Tell the guard a pid ("pvmd" or "pe"). */
void guard_tell(master *m, const char *what, int pid)
{
    char line[64];
    int n;

    if (m->guard_fd < 0 || pid <= 0)
        return;
    n = snprintf(line, sizeof line, "%s %d\n", what, pid);
    if (write(m->guard_fd, line, (size_t)n) != n) {
        /* the guard is gone: nothing will clean up after a kill -9 */
    }
}

void guard_pvmd_started(master *m)
{
    char file[1200];
    m->pvmd_pid = pvmd_pid_in(m->vm_dir, file, sizeof file);
    guard_tell(m, "pvmd", m->pvmd_pid);
}

/* After an orderly halt: the guard waits for the pvmd to go and
 * removes the directory; the master waits for the guard, so nothing of
 * the run is left when it exits. */
void guard_finish(master *m)
{
    int st;

    if (m->guard_fd < 0)
        return;
    if (write(m->guard_fd, "done\n", 5) != 5) {
        /* guard gone; the directory may stay */
    }
    close(m->guard_fd);
    m->guard_fd = -1;
    while (waitpid(m->guard_pid, &st, 0) < 0 && errno == EINTR)
        ;
    m->guard_pid = 0;
}

int guard_check_join(char *err, size_t errlen)
{
    const char *dir = getenv("PVM_TMP");
    char file[1200];
    struct stat st;
    int pid;

    if (dir == NULL || dir[0] == '\0')
        dir = "/tmp";
    pid = pvmd_pid_in(dir, file, sizeof file);
    if (stat(file, &st) != 0) {
        snprintf(err, errlen, "no virtual machine to join: no pvmd address "
                 "file '%s' (start one with 'pvm', or run without --join "
                 "for a private one)", file);
        return -1;
    }
    if (!proc_is(pid, "pvmd")) {
        snprintf(err, errlen, "stale pvmd address file '%s': its pvmd "
                 "(pid %d) is not running; remove the file and the "
                 "pvmtmp%d.0 socket beside it, or run without --join",
                 file, pid, pid);
        return -1;
    }
    return 0;
}
