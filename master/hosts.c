/*
 * hosts.c: the hosts the master runs its PEs on (--hosts FILE, --host
 * NAME).  Reads a PVM hostfile or a plain list of names, checks every
 * line before anything is started, and says why a name cannot work:
 * it does not resolve here, or (for the master's own pvmd) it resolves
 * to a loopback address, which makes pvmd refuse every pvm_addhosts
 * with PvmIPLoopback.  pvmrun.c adds the hosts and spawns on them.
 *
 * Hostfile syntax (the subset of PVM's that makes sense here):
 *   # comment                       to the end of the line
 *   NAME [OPTION=VALUE ...]         a host to add and to run PEs on
 *   * OPTION=VALUE ...              defaults for the lines that follow
 *   &NAME [OPTION=VALUE ...]        options only: used if --host NAME
 *   .                               the master's own host
 * OPTION is one of lo so dx ep sp bx wd ip id (see pvmd3(1)).  Listing
 * a host more than once gives it a larger share of the PEs.
 */
#include <arpa/inet.h>
#include <errno.h>
#include <netdb.h>
#include <netinet/in.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

#include "master.h"

static const char *const host_opts[] = {
    "lo", "so", "dx", "ep", "sp", "bx", "wd", "ip", "id"
};
#define NHOST_OPTS (sizeof host_opts / sizeof host_opts[0])

/* Described-only entries (&NAME) and their options. */
typedef struct host_desc {
    char name[256];
    char opts[1024];        /* its own */
    char defaults[1024];    /* of the '*' line above it */
} host_desc;

static int valid_name(const char *n)
{
    const char *p;

    if (strcmp(n, ".") == 0)
        return 1;
    if (n[0] == '\0' || n[0] == '-' || n[0] == '.' || strlen(n) > 255)
        return 0;
    for (p = n; *p; p++)
        if (!((*p >= 'a' && *p <= 'z') || (*p >= 'A' && *p <= 'Z')
              || (*p >= '0' && *p <= '9') || *p == '.' || *p == '-'
              || *p == '_'))
            return 0;
    return 1;
}

/* Check one OPTION=VALUE token; 0 or -1 with err (where names it). */
static int check_opt(const char *tok, const char *where, char *err,
                     size_t errlen)
{
    const char *eq = strchr(tok, '=');
    size_t k;

    if (eq && eq[1] != '\0')
        for (k = 0; k < NHOST_OPTS; k++)
            if (strlen(host_opts[k]) == (size_t)(eq - tok)
                && strncmp(tok, host_opts[k], (size_t)(eq - tok)) == 0) {
                if (k == 1 && strcmp(eq + 1, "pw") != 0
                    && strcmp(eq + 1, "ms") != 0)
                    break;
                return 0;
            }
    snprintf(err, errlen, "%s: bad host option '%s' (expected OPTION=VALUE "
             "with OPTION one of lo so dx ep sp bx wd ip id, so=pw or "
             "so=ms)", where, tok);
    return -1;
}

/* Is option key (e.g. "ep") set in the space-separated list opts? */
static int has_opt(const char *opts, const char *key)
{
    size_t kl = strlen(key);
    const char *p = opts;

    while ((p = strstr(p, key)) != NULL) {
        if ((p == opts || p[-1] == ' ') && p[kl] == '=')
            return 1;
        p += kl;
    }
    return 0;
}

/* Value of option key in opts into out ("" if absent). */
static void opt_value(const char *opts, const char *key, char *out,
                      size_t len)
{
    size_t kl = strlen(key), n;
    const char *p = opts;

    out[0] = '\0';
    while ((p = strstr(p, key)) != NULL) {
        if ((p == opts || p[-1] == ' ') && p[kl] == '=') {
            p += kl + 1;
            n = strcspn(p, " ");
            snprintf(out, len, "%.*s", (int)n, p);
            return;
        }
        p += kl;
    }
}

/* Append one host: name, its own options, then the defaults it does not
 * override.  0 or -1 with err. */
static int add_entry(master *m, const char *name, const char *own,
                     const char *defaults, const char *where, char *err,
                     size_t errlen)
{
    master_host *h;
    char opts[2100], tok[1024];
    const char *p = defaults;
    size_t n;

    if (m->nhosts >= MASTER_MAX_HOSTS) {
        snprintf(err, errlen, "%s: too many hosts (at most %d)", where,
                 MASTER_MAX_HOSTS);
        return -1;
    }
    snprintf(opts, sizeof opts, "%s", own);
    while (*p) {
        p += strspn(p, " ");
        n = strcspn(p, " ");
        if (n == 0)
            break;
        snprintf(tok, sizeof tok, "%.*s", (int)n, p);
        *strchr(tok, '=') = '\0';
        if (!has_opt(own, tok)) {
            size_t l = strlen(opts);
            snprintf(opts + l, sizeof opts - l, "%s%.*s", l ? " " : "",
                     (int)n, p);
        }
        p += n;
    }
    h = &m->hosts[m->nhosts];
    memset(h, 0, sizeof *h);
    snprintf(h->name, sizeof h->name, "%s", name);
    snprintf(h->where, sizeof h->where, "%s", where);
    n = (size_t)snprintf(h->spec, sizeof h->spec, "%s%s%s", name,
                         opts[0] ? " " : "", opts);
    if (n >= sizeof h->spec) {
        snprintf(err, errlen, "%s: options of host '%s' too long", where,
                 name);
        return -1;
    }
    h->local = strcmp(name, ".") == 0;
    h->has_ep = has_opt(opts, "ep");
    if (h->local && opts[0]) {
        snprintf(err, errlen, "%s: host '.' (the master's own) takes no "
                 "options (got '%s')", where, opts);
        return -1;
    }
    m->nhosts++;
    return 0;
}

/* Split a line's options (after the name) into a checked, single-spaced
 * list.  0 or -1 with err. */
static int collect_opts(char *rest, char *out, size_t len, const char *where,
                        char *err, size_t errlen)
{
    char *tok, *save = NULL;

    out[0] = '\0';
    for (tok = strtok_r(rest, " \t\r\n", &save); tok;
         tok = strtok_r(NULL, " \t\r\n", &save)) {
        size_t l = strlen(out);
        if (check_opt(tok, where, err, errlen))
            return -1;
        if (l + strlen(tok) + 2 > len) {
            snprintf(err, errlen, "%s: host options too long", where);
            return -1;
        }
        snprintf(out + l, len - l, "%s%s", l ? " " : "", tok);
    }
    return 0;
}

static int load_file(master *m, const char *path, host_desc *desc,
                     int *ndesc, char *err, size_t errlen)
{
    FILE *f = fopen(path, "r");
    char line[4096], defaults[1024] = "", where[300], opts[1024];
    int lineno = 0, rc = 0, listed = 0;

    if (f == NULL) {
        snprintf(err, errlen, "cannot open hosts file '%s': %s", path,
                 strerror(errno));
        return -1;
    }
    while (rc == 0 && fgets(line, sizeof line, f)) {
        char *p = line, *name, *hash = strchr(line, '#');
        size_t n;

        lineno++;
        snprintf(where, sizeof where, "%s:%d", path, lineno);
        if (strchr(line, '\n') == NULL && !feof(f)) {
            snprintf(err, errlen, "%s: line too long (at most %zu bytes)",
                     where, sizeof line - 2);
            rc = -1;
            break;
        }
        if (hash)
            *hash = '\0';
        p += strspn(p, " \t\r\n");
        if (*p == '\0')
            continue;
        n = strcspn(p, " \t\r\n");
        name = p;
        p += n;
        if (*p)
            *p++ = '\0';
        if (collect_opts(p, opts, sizeof opts, where, err, errlen)) {
            rc = -1;
            break;
        }
        if (strcmp(name, "*") == 0) {
            snprintf(defaults, sizeof defaults, "%s", opts);
            continue;
        }
        if (name[0] == '&') {
            if (!valid_name(name + 1) || strcmp(name, "&.") == 0) {
                snprintf(err, errlen, "%s: bad host name '%s' (expected "
                         "&NAME with letters, digits, '.', '-', '_')",
                         where, name);
                rc = -1;
            } else if (*ndesc < MASTER_MAX_HOSTS) {
                host_desc *d = &desc[*ndesc];
                snprintf(d->name, sizeof d->name, "%s", name + 1);
                snprintf(d->opts, sizeof d->opts, "%s", opts);
                snprintf(d->defaults, sizeof d->defaults, "%s", defaults);
                (*ndesc)++;
            }
            continue;
        }
        if (!valid_name(name)) {
            snprintf(err, errlen, "%s: bad host name '%s' (expected a name "
                     "or address with letters, digits, '.', '-', '_', or "
                     "'.' for the master's host)", where, name);
            rc = -1;
            break;
        }
        /* '.' is already in the machine: defaults do not apply */
        rc = add_entry(m, name, opts, strcmp(name, ".") ? defaults : "",
                       where, err, errlen);
        listed++;
    }
    if (rc == 0 && ferror(f)) {
        snprintf(err, errlen, "cannot read hosts file '%s': %s", path,
                 strerror(errno));
        rc = -1;
    }
    fclose(f);
    if (rc == 0 && listed == 0) {
        snprintf(err, errlen, "hosts file '%s' names no host (expected one "
                 "host name per line)", path);
        rc = -1;
    }
    return rc;
}

/* Resolve name to its first IPv4 address; 0, or a getaddrinfo code. */
int hosts_resolve(const char *name, struct in_addr *addr)
{
    struct addrinfo hints, *ai = NULL;
    int rc;

    memset(&hints, 0, sizeof hints);
    hints.ai_family = AF_INET;
    hints.ai_socktype = SOCK_DGRAM;
    rc = getaddrinfo(name, NULL, &hints, &ai);
    if (rc != 0)
        return rc;
    *addr = ((struct sockaddr_in *)ai->ai_addr)->sin_addr;
    freeaddrinfo(ai);
    return 0;
}

int hosts_is_loopback(struct in_addr a)
{
    return (ntohl(a.s_addr) >> 24) == 127;
}

void hosts_loopback_hint(const char *name, char *out, size_t len)
{
    if (strncmp(name, "localhost", 9) == 0)
        snprintf(out, len, "PVM refuses to add hosts while the master's "
                 "pvmd runs under a loopback address (PvmIPLoopback); a "
                 "pvmd started as '%s' (by a master without --hosts/--host, "
                 "or by 'pvm -nlocalhost') cannot grow: halt it and let "
                 "the master start its own, or start it under a name that "
                 "resolves to this host's network address in /etc/hosts",
                 name);
    else
        snprintf(out, len, "PVM refuses to add hosts while the master's "
                 "pvmd runs under a loopback address (PvmIPLoopback); map "
                 "'%s' to this host's network address in /etc/hosts "
                 "(Debian maps the host name to 127.0.1.1), or give "
                 "--pvmd-name NAME with a name that resolves to it", name);
}

int hosts_load(master *m, char *err, size_t errlen)
{
    static host_desc desc[MASTER_MAX_HOSTS];
    int ndesc = 0, i, k, rc;

    m->nhosts = 0;
    if (m->o.hosts_file
        && load_file(m, m->o.hosts_file, desc, &ndesc, err, errlen))
        return -1;
    for (i = 0; i < m->o.host_arg.n; i++) {
        char buf[1200], opts[1024], where[300], *name, *rest;
        const char *own = "", *defs = "";

        snprintf(where, sizeof where, "--host '%s'", m->o.host_arg.v[i]);
        snprintf(buf, sizeof buf, "%s", m->o.host_arg.v[i]);
        name = buf + strspn(buf, " \t");
        rest = name + strcspn(name, " \t");
        if (*rest)
            *rest++ = '\0';
        else
            rest = name + strlen(name);
        if (!valid_name(name)) {
            snprintf(err, errlen, "bad value for '--host': '%s' (expected "
                     "a host name, optionally followed by hostfile options "
                     "such as ep=DIR, or '.' for the master's host)",
                     m->o.host_arg.v[i]);
            return -1;
        }
        if (collect_opts(rest, opts, sizeof opts, where, err, errlen))
            return -1;
        /* no options given: those of a '&NAME' line, if any */
        for (k = 0; k < ndesc && !opts[0]; k++)
            if (strcmp(desc[k].name, name) == 0) {
                own = desc[k].opts;
                defs = desc[k].defaults;
            }
        if (add_entry(m, name, opts[0] ? opts : own, opts[0] ? "" : defs,
                      where, err, errlen))
            return -1;
    }
    /* every name must resolve here: the master's pvmd looks it up */
    for (i = 0; i < m->nhosts; i++) {
        master_host *h = &m->hosts[i];
        char ip[256];
        struct in_addr a;

        if (h->local)
            continue;
        opt_value(h->spec + strlen(h->name), "ip", ip, sizeof ip);
        rc = hosts_resolve(ip[0] ? ip : h->name, &a);
        if (rc != 0) {
            snprintf(err, errlen, "%s: host '%s' does not resolve on this "
                     "host: %s (add it to /etc/hosts or DNS)", h->where,
                     ip[0] ? ip : h->name, gai_strerror(rc));
            return -1;
        }
        h->addr = a;
    }
    return 0;
}

int hosts_check_pvmd_name(const master *m, char *name, size_t len,
                          char *err, size_t errlen)
{
    char hint[600];
    struct in_addr a;
    int rc;

    if (m->o.pvmd_name)
        snprintf(name, len, "%s", m->o.pvmd_name);
    else if (m->nhosts == 0)
        snprintf(name, len, "localhost");
    else if (gethostname(name, len) != 0 || name[0] == '\0') {
        snprintf(err, errlen, "cannot read this host's name (gethostname: "
                 "%s); give --pvmd-name NAME", strerror(errno));
        return -1;
    }
    if (m->nhosts == 0)
        return 0;
    rc = hosts_resolve(name, &a);
    if (rc != 0) {
        snprintf(err, errlen, "cannot run across hosts: this host's name "
                 "'%s' does not resolve: %s (add it to /etc/hosts with "
                 "this host's network address, or give --pvmd-name NAME)",
                 name, gai_strerror(rc));
        return -1;
    }
    if (hosts_is_loopback(a)) {
        hosts_loopback_hint(name, hint, sizeof hint);
        snprintf(err, errlen, "cannot run across hosts: this host's name "
                 "'%s' resolves to %s: %s", name, inet_ntoa(a), hint);
        return -1;
    }
    return 0;
}
