#include "core/log.h"

#include <stdarg.h>
#include <string.h>

static bool g_verbose;
static int g_errors, g_warns;

void log_set_verbose(bool verbose) { g_verbose = verbose; }
bool log_is_verbose(void) { return g_verbose; }
int log_error_count(void) { return g_errors; }
int log_warn_count(void) { return g_warns; }

static void vlog(const char *tag, const char *fmt, va_list ap)
{
    char line[2048];
    vsnprintf(line, sizeof line, fmt, ap);
    size_t n = strlen(line);
    while (n && line[n - 1] == '\n') line[--n] = 0;
    fprintf(stderr, "bounce: %s%s\n", tag, line);
}

void log_error(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    g_errors++;
    vlog("error: ", fmt, ap);
    va_end(ap);
}

void log_warn(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    g_warns++;
    vlog("warning: ", fmt, ap);
    va_end(ap);
}

void log_info(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vlog("", fmt, ap);
    va_end(ap);
}

void log_verbose(const char *fmt, ...)
{
    if (!g_verbose) return;
    va_list ap;
    va_start(ap, fmt);
    vlog("", fmt, ap);
    va_end(ap);
}

void bn_abort(const char *expr, const char *file, int line, const char *fmt, ...)
{
    fprintf(stderr, "bounce: internal error: %s:%d: %s", file, line, expr);
    if (fmt) {
        va_list ap;
        va_start(ap, fmt);
        fputs(": ", stderr);
        vfprintf(stderr, fmt, ap);
        va_end(ap);
    }
    fputc('\n', stderr);
    abort();
}

void *bn_xmalloc(size_t size)
{
    void *p = malloc(size ? size : 1);
    BN_CHECKF(p, "out of memory (%zu bytes)", size);
    return p;
}

void *bn_xcalloc(size_t count, size_t size)
{
    void *p = calloc(count ? count : 1, size ? size : 1);
    BN_CHECKF(p, "out of memory (%zu x %zu bytes)", count, size);
    return p;
}

void *bn_xrealloc(void *p, size_t size)
{
    void *q = realloc(p, size ? size : 1);
    BN_CHECKF(q, "out of memory (%zu bytes)", size);
    return q;
}

char *bn_xstrdup(const char *s)
{
    size_t n = strlen(s) + 1;
    return memcpy(bn_xmalloc(n), s, n);
}

void *bn_try_alloc(size_t count, size_t size, const char *what)
{
    if (size && count > (size_t)-1 / size) {
        log_error("%s: size overflows (%zu x %zu bytes)", what, count, size);
        return NULL;
    }
    void *p = calloc(count ? count : 1, size ? size : 1);
    if (!p) log_error("%s: out of memory (%zu bytes)", what, count * size);
    return p;
}
