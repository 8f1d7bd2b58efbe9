/*
 * web.c: the HTTP side of bin/master --serve (see web.h), on
 * libmicrohttpd (Debian's libmicrohttpd-dev; a maintained HTTP/1.1
 * parser, so this file only routes).  One thread per connection, so a
 * long poll for the next frame can wait on a condition variable; at most
 * WEB_MAX_CONN connections.
 *
 * Routes (every one needs the per-run token and an allowed Host):
 *   GET  /  /index.html  /app.js  /style.css     the page (built in)
 *   GET  /api/state                               settings, histogram
 *   GET  /api/frame?after=N                       next frame, raw RGBA
 *   POST /api/cmd?interactive=0|1                 scene lines
 *   POST /api/save?what=scene|frame               into the output dir
 *   POST /api/quit
 *
 * The token (WEB_TOKEN_LEN hex digits from /dev/urandom) comes in the
 * printed URL's query; the answer sets it as a SameSite=Strict cookie, so
 * the page's own requests carry it.  The Host header must name this
 * machine by an IP literal or 'localhost' (with --serve-remote also its
 * host name) and the right port: a page from another site that rebinds
 * its DNS name to this address is refused.  Bodies over WEB_BODY_MAX are
 * refused with 413 before they are read.
 */
#include <arpa/inet.h>
#include <errno.h>
#include <fcntl.h>
#include <microhttpd.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "clock.h"
#include "web.h"
#include "www.h"

#define WEB_MAX_CONN 32
#define POLL_WAIT_S 15      /* a long poll answers 204 after this long */
#define SAVE_WAIT_S 60

struct web_server {
    struct MHD_Daemon *d;
    web_shared *sh;             /* borrowed */
    int port;
    int remote;                 /* --serve-remote */
    char myname[256];           /* gethostname(), for remote */
    char token[WEB_TOKEN_LEN + 1];
    char url[400];
};

/* One request's body, collected across the handler's calls. */
typedef struct req_body {
    size_t len;
    int too_big;
    char buf[WEB_BODY_MAX + 1];
} req_body;

int web_parse_addr(const char *spec, int remote, char *host, size_t hostlen,
                   int *port, char *err, size_t errlen)
{
    const char *colon = strrchr(spec, ':'), *ps = colon ? colon + 1 : spec;
    struct in_addr a;
    char *end;
    long p;

    if (colon) {
        if ((size_t)(colon - spec) >= hostlen || colon == spec) {
            snprintf(err, errlen, "bad value for '--serve': '%s' (expected "
                     "[ADDR:]PORT, ADDR an IPv4 address)", spec);
            return -1;
        }
        snprintf(host, hostlen, "%.*s", (int)(colon - spec), spec);
    } else {
        snprintf(host, hostlen, "127.0.0.1");
    }
    errno = 0;
    p = strtol(ps, &end, 10);
    if (*ps == '\0' || *end || errno || p < 0 || p > 65535) {
        snprintf(err, errlen, "bad value for '--serve': '%s' (expected "
                 "[ADDR:]PORT, PORT 0..65535)", spec);
        return -1;
    }
    if (strcmp(host, "localhost") == 0)
        snprintf(host, hostlen, "127.0.0.1");
    if (inet_pton(AF_INET, host, &a) != 1) {
        snprintf(err, errlen, "bad value for '--serve': '%s' (expected "
                 "ADDR an IPv4 address such as 127.0.0.1)", spec);
        return -1;
    }
    if ((ntohl(a.s_addr) >> 24) != 127 && !remote) {
        snprintf(err, errlen, "'--serve %s' is not a loopback address "
                 "(expected 127.x.x.x, or add '--serve-remote' to let other "
                 "machines reach the viewer)", spec);
        return -1;
    }
    *port = (int)p;
    return 0;
}

/* ---- checks ---- */

static int same_token(const char *a, const char *b)
{
    size_t i;
    unsigned diff = 0;

    if (a == NULL || strlen(a) != WEB_TOKEN_LEN)
        return 0;
    for (i = 0; i < WEB_TOKEN_LEN; i++)
        diff |= (unsigned)(a[i] ^ b[i]);
    return diff == 0;
}

/* Does Host name this machine by a name no DNS can rebind? */
static int host_ok(const web_server *w, const char *h)
{
    char name[300];
    const char *colon;
    struct in_addr a;
    struct in6_addr a6;
    long port;
    char *end;

    if (h == NULL || strlen(h) >= sizeof name)
        return 0;
    if (h[0] == '[') {
        const char *close = strchr(h, ']');
        if (close == NULL || close[1] != ':')
            return 0;
        snprintf(name, sizeof name, "%.*s", (int)(close - h - 1), h + 1);
        colon = close + 1;
        if (inet_pton(AF_INET6, name, &a6) != 1)
            return 0;
    } else {
        colon = strrchr(h, ':');
        if (colon == NULL)
            return 0;
        snprintf(name, sizeof name, "%.*s", (int)(colon - h), h);
        if (inet_pton(AF_INET, name, &a) != 1
            && strcmp(name, "localhost") != 0
            && !(w->remote && w->myname[0] && strcmp(name, w->myname) == 0))
            return 0;
    }
    errno = 0;
    port = strtol(colon + 1, &end, 10);
    return !errno && *end == '\0' && port == w->port;
}

/* ---- answers ---- */

static enum MHD_Result answer(struct MHD_Connection *c, unsigned status,
                              const char *type, const void *data,
                              size_t len, const char *cookie)
{
    struct MHD_Response *r;
    enum MHD_Result rc;

    r = MHD_create_response_from_buffer(len, (void *)data,
                                        MHD_RESPMEM_MUST_COPY);
    if (r == NULL)
        return MHD_NO;
    MHD_add_response_header(r, "Content-Type", type);
    MHD_add_response_header(r, "Cache-Control", "no-store");
    MHD_add_response_header(r, "X-Content-Type-Options", "nosniff");
    MHD_add_response_header(r, "Content-Security-Policy",
                            "default-src 'self'; img-src 'self' data:; "
                            "frame-ancestors 'none'");
    if (cookie)
        MHD_add_response_header(r, "Set-Cookie", cookie);
    rc = MHD_queue_response(c, status, r);
    MHD_destroy_response(r);
    return rc;
}

static enum MHD_Result text(struct MHD_Connection *c, unsigned status,
                            const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

static enum MHD_Result text(struct MHD_Connection *c, unsigned status,
                            const char *fmt, ...)
{
    char msg[1600];
    va_list ap;
    int n;

    va_start(ap, fmt);
    n = vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    if (n < 0)
        n = 0;
    if ((size_t)n >= sizeof msg)
        n = sizeof msg - 1;
    return answer(c, status, "text/plain; charset=utf-8", msg, (size_t)n,
                  NULL);
}

/* Append JSON text; *n past the end means it did not fit. */
static void jput(char *b, size_t cap, size_t *n, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));

static void jput(char *b, size_t cap, size_t *n, const char *fmt, ...)
{
    va_list ap;
    int k;

    if (*n >= cap)
        return;
    va_start(ap, fmt);
    k = vsnprintf(b + *n, cap - *n, fmt, ap);
    va_end(ap);
    *n += k < 0 ? cap : (size_t)k;
}

static void jstr(char *b, size_t cap, size_t *n, const char *s)
{
    jput(b, cap, n, "\"");
    for (; *s; s++) {
        unsigned char ch = (unsigned char)*s;
        if (ch == '"' || ch == '\\')
            jput(b, cap, n, "\\%c", ch);
        else if (ch < 0x20)
            jput(b, cap, n, "\\u%04x", ch);
        else
            jput(b, cap, n, "%c", ch);
    }
    jput(b, cap, n, "\"");
}

static void jramp(char *b, size_t cap, size_t *n, const char *name,
                  const vp_ramp *r)
{
    int i;

    jput(b, cap, n, "\"%s\":[", name);
    for (i = 0; i < r->n; i++)
        jput(b, cap, n, "%s[%.9g,%.9g]", i ? "," : "", (double)r->x[i],
             (double)r->y[i]);
    jput(b, cap, n, "],");
}

/* The state for the page: settings, view, histogram (sh->mu held). */
static size_t state_json(const web_shared *sh, char *b, size_t cap)
{
    static const char *modes[] = {"classified", "octree", "brute", "post"};
    const vp_params *p = &sh->want->p;
    size_t n = 0;
    int i;

    jput(b, cap, &n, "{\"state_seq\":%llu,\"want_seq\":%llu,",
         (unsigned long long)sh->state_seq,
         (unsigned long long)sh->want_seq);
    jramp(b, cap, &n, "opacity_scalar", &p->opacity_scalar);
    jramp(b, cap, &n, "opacity_gradient", &p->opacity_gradient);
    jput(b, cap, &n, "\"color\":[");
    for (i = 0; i < p->color.n; i++)
        jput(b, cap, &n, "%s[%.9g,%.9g,%.9g,%.9g]", i ? "," : "",
             (double)p->color.x[i], (double)p->color.rgb[i][0],
             (double)p->color.rgb[i][1], (double)p->color.rgb[i][2]);
    jput(b, cap, &n, "],\"shading\":%d,\"phong\":[%.9g,%.9g,%.9g,%.9g],"
         "\"two_sided\":%d,\"depthcue\":%d,\"dc\":[%.9g,%.9g],"
         "\"quality\":[%d,%.9g],\"mode\":\"%s\",\"view\":[", p->shading,
         (double)p->ambient, (double)p->diffuse, (double)p->specular,
         (double)p->shininess, p->two_sided, p->depthcue,
         (double)p->dc_front, (double)p->dc_density, p->slices_per_voxel,
         (double)p->image_scale,
         p->mode >= 0 && p->mode < 4 ? modes[p->mode] : "?");
    for (i = 0; i < 16; i++)
        jput(b, cap, &n, "%s%.17g", i ? "," : "", p->view[i]);
    jput(b, cap, &n, "],\"zoom\":%.17g,\"tx\":%.17g,\"ty\":%.17g,"
         "\"image\":[%d,%d],\"range\":[%.9g,%.9g],\"presets\":",
         p->zoom, p->tx, p->ty, p->width, p->height, sh->vmin, sh->vmax);
    jstr(b, cap, &n, serve_preset_names());
    jput(b, cap, &n, ",\"note\":");
    jstr(b, cap, &n, sh->note);
    jput(b, cap, &n, ",\"hist\":[");
    for (i = 0; i < WEB_HIST_BINS; i++)
        jput(b, cap, &n, "%s%llu", i ? "," : "",
             (unsigned long long)sh->hist[i]);
    jput(b, cap, &n, "]}");
    return n;
}

static enum MHD_Result get_frame(web_server *w, struct MHD_Connection *c)
{
    web_shared *sh = w->sh;
    const char *a = MHD_lookup_connection_value(c, MHD_GET_ARGUMENT_KIND,
                                                "after");
    unsigned long long after = 0;
    struct timespec ts;
    struct MHD_Response *r;
    enum MHD_Result rc;
    char info[400], *end;

    if (a) {
        errno = 0;
        after = strtoull(a, &end, 10);
        if (*a == '\0' || *a == '-' || *end || errno)
            return text(c, MHD_HTTP_BAD_REQUEST, "bad value for 'after': "
                        "'%.40s' (expected a frame number)", a);
    }
    clk_deadline(&ts, POLL_WAIT_S * 1000L);
    pthread_mutex_lock(&sh->mu);
    while (sh->frame_seq <= after && !sh->stopping)
        if (pthread_cond_timedwait(&sh->frame_cv, &sh->mu, &ts) != 0)
            break;
    if (sh->frame_seq <= after || sh->rgba == NULL) {
        pthread_mutex_unlock(&sh->mu);
        return answer(c, MHD_HTTP_NO_CONTENT, "text/plain", "", 0, NULL);
    }
    r = MHD_create_response_from_buffer((size_t)sh->w * sh->h * 4,
                                        sh->rgba, MHD_RESPMEM_MUST_COPY);
    snprintf(info, sizeof info, "%llu %llu %d %d %d %llu",
             (unsigned long long)sh->frame_seq,
             (unsigned long long)sh->frame_applied, sh->w, sh->h,
             sh->frame_refined, (unsigned long long)sh->state_seq);
    if (r) {
        MHD_add_response_header(r, "X-Pvr-Frame", info);
        snprintf(info, sizeof info, "%.3f %.3f %.3f %.3f %.3f %.1f",
                 sh->t_setup, sh->t_render, sh->t_composite, sh->t_collect,
                 sh->t_total, sh->fps);
        MHD_add_response_header(r, "X-Pvr-Time", info);
    }
    pthread_mutex_unlock(&sh->mu);
    if (r == NULL)
        return MHD_NO;
    MHD_add_response_header(r, "Content-Type", "application/octet-stream");
    MHD_add_response_header(r, "Cache-Control", "no-store");
    rc = MHD_queue_response(c, MHD_HTTP_OK, r);
    MHD_destroy_response(r);
    return rc;
}

static enum MHD_Result post_save(web_server *w, struct MHD_Connection *c)
{
    web_shared *sh = w->sh;
    const char *what = MHD_lookup_connection_value(c, MHD_GET_ARGUMENT_KIND,
                                                   "what");
    struct timespec ts;
    uint64_t mine;
    int kind, rc;
    char msg[1200];

    if (what && strcmp(what, "scene") == 0)
        kind = WEB_REQ_SAVE_SCENE;
    else if (what && strcmp(what, "frame") == 0)
        kind = WEB_REQ_SAVE_FRAME;
    else
        return text(c, MHD_HTTP_BAD_REQUEST, "bad value for 'what': "
                    "'%.40s' (expected scene or frame)", what ? what : "");
    clk_deadline(&ts, SAVE_WAIT_S * 1000L);
    pthread_mutex_lock(&sh->mu);
    while (sh->req != WEB_REQ_NONE && !sh->stopping)
        if (pthread_cond_timedwait(&sh->frame_cv, &sh->mu, &ts) != 0)
            break;
    if (sh->req != WEB_REQ_NONE || sh->stopping) {
        pthread_mutex_unlock(&sh->mu);
        return text(c, MHD_HTTP_SERVICE_UNAVAILABLE, "the master is busy "
                    "saving or stopping");
    }
    sh->req = kind;
    mine = ++sh->req_seq;
    pthread_cond_signal(&sh->wake);
    while (sh->req_done < mine && !sh->stopping)
        if (pthread_cond_timedwait(&sh->frame_cv, &sh->mu, &ts) != 0)
            break;
    rc = sh->req_done >= mine ? sh->req_rc : -1;
    snprintf(msg, sizeof msg, "%s", sh->req_done >= mine ? sh->req_msg
             : "the save did not finish");
    if (rc == 0)
        snprintf(sh->note, sizeof sh->note, "saved %s", msg);
    pthread_mutex_unlock(&sh->mu);
    return text(c, rc == 0 ? MHD_HTTP_OK : MHD_HTTP_INTERNAL_SERVER_ERROR,
                "%s", msg);
}

/* ---- the handler ---- */

static enum MHD_Result handle(void *cls, struct MHD_Connection *c,
                              const char *url, const char *method,
                              const char *version, const char *upload,
                              size_t *upload_len, void **con_cls)
{
    web_server *w = cls;
    web_shared *sh = w->sh;
    req_body *rb = *con_cls;
    const char *qtok, *tok, *type = NULL;
    const void *data;
    size_t len;
    int post = strcmp(method, "POST") == 0;
    char cookie[200], err[1600];

    (void)version;
    if (rb == NULL) {
        /* first call, headers only: refuse before reading any body */
        const char *cl;
        if (!host_ok(w, MHD_lookup_connection_value(c, MHD_HEADER_KIND,
                                                    "Host")))
            return text(c, MHD_HTTP_FORBIDDEN, "refused: the Host header "
                        "must name this machine by address or 'localhost' "
                        "with port %d", w->port);
        qtok = MHD_lookup_connection_value(c, MHD_GET_ARGUMENT_KIND,
                                           "token");
        tok = MHD_lookup_connection_value(c, MHD_COOKIE_KIND, "pvr_token");
        if (!same_token(qtok, w->token) && !same_token(tok, w->token))
            return text(c, MHD_HTTP_FORBIDDEN, "refused: no valid token "
                        "(open the URL the master printed)");
        if (!post && strcmp(method, "GET") != 0)
            return text(c, MHD_HTTP_METHOD_NOT_ALLOWED, "method '%.20s' "
                        "not allowed (expected GET or POST)", method);
        cl = MHD_lookup_connection_value(c, MHD_HEADER_KIND,
                                         "Content-Length");
        if (cl && strtoull(cl, NULL, 10) > WEB_BODY_MAX)
            return text(c, MHD_HTTP_CONTENT_TOO_LARGE, "request body too "
                        "large (expected at most %d bytes)", WEB_BODY_MAX);
        rb = calloc(1, sizeof *rb);
        if (rb == NULL)
            return MHD_NO;
        *con_cls = rb;
        return MHD_YES;
    }
    if (*upload_len > 0) {
        if (rb->len + *upload_len > WEB_BODY_MAX)
            rb->too_big = 1;
        else
            memcpy(rb->buf + rb->len, upload, *upload_len);
        rb->len += *upload_len;
        *upload_len = 0;
        return MHD_YES;
    }
    if (rb->too_big)
        return text(c, MHD_HTTP_CONTENT_TOO_LARGE, "request body too large "
                    "(expected at most %d bytes)", WEB_BODY_MAX);
    rb->buf[rb->len] = '\0';

    qtok = MHD_lookup_connection_value(c, MHD_GET_ARGUMENT_KIND, "token");
    cookie[0] = '\0';
    if (same_token(qtok, w->token))
        snprintf(cookie, sizeof cookie, "pvr_token=%s; Path=/; HttpOnly; "
                 "SameSite=Strict", w->token);
    if (!post) {
        if (rb->len > 0)
            return text(c, MHD_HTTP_BAD_REQUEST, "a GET has no body");
        if (strcmp(url, "/api/state") == 0) {
            static char json[64 * 1024];
            static pthread_mutex_t jmu = PTHREAD_MUTEX_INITIALIZER;
            enum MHD_Result rc;
            pthread_mutex_lock(&jmu);
            pthread_mutex_lock(&sh->mu);
            len = state_json(sh, json, sizeof json);
            pthread_mutex_unlock(&sh->mu);
            rc = len >= sizeof json
                ? text(c, MHD_HTTP_INTERNAL_SERVER_ERROR, "state too large")
                : answer(c, MHD_HTTP_OK, "application/json", json, len,
                         cookie[0] ? cookie : NULL);
            pthread_mutex_unlock(&jmu);
            return rc;
        }
        if (strcmp(url, "/api/frame") == 0)
            return get_frame(w, c);
        if (www_find(strcmp(url, "/") == 0 ? "/index.html" : url, &data,
                     &len, &type) == 0)
            return answer(c, MHD_HTTP_OK, type, data, len,
                          cookie[0] ? cookie : NULL);
        return text(c, MHD_HTTP_NOT_FOUND, "no such page '%.100s'", url);
    }
    if (memchr(rb->buf, '\0', rb->len) != NULL)
        return text(c, MHD_HTTP_BAD_REQUEST, "a NUL byte in the body");
    if (strcmp(url, "/api/cmd") == 0) {
        const char *iv = MHD_lookup_connection_value(c,
                                                     MHD_GET_ARGUMENT_KIND,
                                                     "interactive");
        int inter = 0, rc;
        if (iv && strcmp(iv, "1") == 0)
            inter = 1;
        else if (iv && strcmp(iv, "0") != 0)
            return text(c, MHD_HTTP_BAD_REQUEST, "bad value for "
                        "'interactive': '%.40s' (expected 0 or 1)", iv);
        pthread_mutex_lock(&sh->mu);
        rc = sh->stopping ? 1 : serve_command(sh, rb->buf, inter, err,
                                              sizeof err);
        len = (size_t)sh->want_seq;
        pthread_mutex_unlock(&sh->mu);
        if (rc > 0)
            return text(c, MHD_HTTP_SERVICE_UNAVAILABLE, "stopping");
        if (rc < 0)
            return text(c, MHD_HTTP_BAD_REQUEST, "%s", err);
        return text(c, MHD_HTTP_OK, "%zu", len);
    }
    if (strcmp(url, "/api/save") == 0)
        return post_save(w, c);
    if (strcmp(url, "/api/quit") == 0) {
        pthread_mutex_lock(&sh->mu);
        sh->quit = 1;
        pthread_cond_signal(&sh->wake);
        pthread_mutex_unlock(&sh->mu);
        return text(c, MHD_HTTP_OK, "quitting");
    }
    return text(c, MHD_HTTP_NOT_FOUND, "no such action '%.100s'", url);
}

static void completed(void *cls, struct MHD_Connection *c, void **con_cls,
                      enum MHD_RequestTerminationCode why)
{
    (void)cls;
    (void)c;
    (void)why;
    free(*con_cls);
    *con_cls = NULL;
}

static void quiet_log(void *cls, const char *fmt, va_list ap)
{
    (void)cls;
    (void)fmt;
    (void)ap;
}

web_server *web_start(web_shared *sh, const char *host, int port,
                      char *err, size_t errlen)
{
    web_server *w = calloc(1, sizeof *w);
    struct sockaddr_in sa;
    const union MHD_DaemonInfo *info;
    unsigned char rnd[WEB_TOKEN_LEN / 2];
    sigset_t block, old;
    int fd, i;

    if (w == NULL) {
        snprintf(err, errlen, "out of memory");
        return NULL;
    }
    w->sh = sh;
    w->remote = (ntohl(inet_addr(host)) >> 24) != 127;
    if (gethostname(w->myname, sizeof w->myname) != 0)
        w->myname[0] = '\0';
    fd = open("/dev/urandom", O_RDONLY | O_CLOEXEC);
    if (fd < 0 || read(fd, rnd, sizeof rnd) != (ssize_t)sizeof rnd) {
        snprintf(err, errlen, "cannot read a token from '/dev/urandom': %s",
                 strerror(errno));
        if (fd >= 0)
            close(fd);
        free(w);
        return NULL;
    }
    close(fd);
    for (i = 0; i < WEB_TOKEN_LEN / 2; i++)
        snprintf(w->token + 2 * i, 3, "%02x", rnd[i]);
    memset(&sa, 0, sizeof sa);
    sa.sin_family = AF_INET;
    sa.sin_port = htons((uint16_t)port);
    inet_pton(AF_INET, host, &sa.sin_addr);
    /* the main thread takes SIGINT/SIGTERM, not the server's threads */
    sigemptyset(&block);
    sigaddset(&block, SIGINT);
    sigaddset(&block, SIGTERM);
    sigaddset(&block, SIGPIPE);
    pthread_sigmask(SIG_BLOCK, &block, &old);
    w->d = MHD_start_daemon(MHD_USE_THREAD_PER_CONNECTION
                            | MHD_USE_INTERNAL_POLLING_THREAD, 0, NULL, NULL,
                            handle, w,
                            MHD_OPTION_SOCK_ADDR, (struct sockaddr *)&sa,
                            MHD_OPTION_CONNECTION_LIMIT,
                            (unsigned)WEB_MAX_CONN,
                            MHD_OPTION_CONNECTION_TIMEOUT, 60u,
                            MHD_OPTION_NOTIFY_COMPLETED, completed, NULL,
                            MHD_OPTION_EXTERNAL_LOGGER, quiet_log, NULL,
                            MHD_OPTION_END);
    pthread_sigmask(SIG_SETMASK, &old, NULL);
    if (w->d == NULL) {
        snprintf(err, errlen, "cannot serve on %s:%d: %s", host, port,
                 errno ? strerror(errno) : "libmicrohttpd refused");
        free(w);
        return NULL;
    }
    info = MHD_get_daemon_info(w->d, MHD_DAEMON_INFO_BIND_PORT);
    w->port = info ? (int)info->port : port;
    /* 0.0.0.0 is no address to browse to: name the machine instead */
    snprintf(w->url, sizeof w->url, "http://%s:%d/?token=%s",
             strcmp(host, "0.0.0.0") == 0 && w->myname[0] ? w->myname : host,
             w->port, w->token);
    return w;
}

const char *web_url(const web_server *w)
{
    return w->url;
}

void web_stop(web_server *w)
{
    if (w == NULL)
        return;
    MHD_stop_daemon(w->d);
    free(w);
}
