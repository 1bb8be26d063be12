#include "core/log.h"

#include <stdarg.h>
#include <string.h>

static bool g_verbose;
static int g_errors, g_warns;
static FILE *g_out; // NULL = stderr

void log_set_output(FILE *f) { g_out = f; }

void log_set_verbose(bool verbose) { g_verbose = verbose; }
bool log_is_verbose(void) { return g_verbose; }
int log_error_count(void) { return g_errors; }
int log_warn_count(void) { return g_warns; }

size_t log_escape(const char *in, char *out, size_t cap)
{
    static const char hex[] = "0123456789abcdef";
    size_t n = 0;
    if (!cap) return 0;
    for (const unsigned char *p = (const unsigned char *)in; *p; p++) {
        // A C1 control in UTF-8 is the pair C2 80..C2 9F: both bytes are escaped.
        bool c1 = (p[0] == 0xC2 && p[1] >= 0x80 && p[1] <= 0x9F) || (p > (const unsigned char *)in && p[-1] == 0xC2 &&
                                                                     p[0] >= 0x80 && p[0] <= 0x9F);
        if (*p < 0x20 || *p == 0x7F || c1) {
            if (n + 4 >= cap) break;
            out[n++] = '\\', out[n++] = 'x', out[n++] = hex[*p >> 4], out[n++] = hex[*p & 15];
        } else {
            if (n + 1 >= cap) break;
            out[n++] = (char)*p;
        }
    }
    out[n] = 0;
    return n;
}

static void vlog(const char *tag, const char *fmt, va_list ap)
{
    char line[2048], safe[4 * sizeof line];
    vsnprintf(line, sizeof line, fmt, ap);
    size_t n = strlen(line);
    while (n && line[n - 1] == '\n') line[--n] = 0;
    log_escape(line, safe, sizeof safe);
    fprintf(g_out ? g_out : stderr, "bounce: %s%s\n", tag, safe);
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
    char msg[1024] = "", safe[4 * sizeof msg];
    if (fmt) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(msg, sizeof msg, fmt, ap);
        va_end(ap);
    }
    log_escape(msg, safe, sizeof safe);
    fprintf(stderr, "bounce: internal error: %s:%d: %s%s%s\n", file, line, expr, fmt ? ": " : "", safe);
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
