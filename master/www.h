/*
 * www.h: the viewer page's files (master/www/), built into bin/master.
 * The table is generated at build time by scripts/embed.sh from the
 * files themselves (the Makefile regenerates it when one changes), so the
 * page needs nothing at run time and no route can reach another file.
 */
#ifndef WWW_H
#define WWW_H

#include <stddef.h>

/* The file served at path ("/index.html"): its bytes (static, not NUL
 * terminated), length and Content-Type.  0, or -1 if there is none. */
int www_find(const char *path, const void **data, size_t *len,
             const char **type);

#endif
