#include "core/util.h"

#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

double time_now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

bool file_exists(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0;
}

bn_result file_read_all(const char *path, size_t max_bytes, uint8_t **data, size_t *size)
{
    *data = NULL;
    *size = 0;
    FILE *f = fopen(path, "rb");
    if (!f) {
        log_error("%s: cannot open: %s", path, strerror(errno));
        return BN_EINPUT;
    }
    struct stat st;
    if (fstat(fileno(f), &st) != 0 || !S_ISREG(st.st_mode)) {
        log_error("%s: not a regular file", path);
        fclose(f);
        return BN_EINPUT;
    }
    if ((uint64_t)st.st_size > max_bytes) {
        log_error("%s: file too large (%lld bytes, limit %zu)", path, (long long)st.st_size, max_bytes);
        fclose(f);
        return BN_EINPUT;
    }
    size_t n = (size_t)st.st_size;
    uint8_t *buf = bn_try_alloc(n + 1, 1, path);
    if (!buf) {
        fclose(f);
        return BN_EFAIL;
    }
    if (n && fread(buf, 1, n, f) != n) {
        log_error("%s: read failed: %s", path, strerror(errno));
        free(buf);
        fclose(f);
        return BN_EFAIL;
    }
    fclose(f);
    buf[n] = 0;
    *data = buf;
    *size = n;
    return BN_OK;
}

bn_result out_file_begin(out_file *o, const char *path, bool overwrite)
{
    memset(o, 0, sizeof *o);
    bn_result r = out_file_check(path, overwrite);
    if (r) return r;
    if (strlen(path) + 32 >= sizeof o->path) {
        log_error("%s: output path too long", path);
        return BN_EINPUT;
    }
    char dir[2048];
    path_dirname(path, dir, sizeof dir);
    snprintf(o->path, sizeof o->path, "%s", path);
    int n = snprintf(o->tmp_path, sizeof o->tmp_path, "%s/.%.1000s.tmp.XXXXXX", dir, path_basename(path));
    if (n < 0 || (size_t)n >= sizeof o->tmp_path) {
        log_error("%s: output path too long", path);
        return BN_EINPUT;
    }
    int fd = mkstemp(o->tmp_path);
    if (fd < 0) {
        log_error("%s: cannot create a temporary file in %s: %s", path, dir, strerror(errno));
        return BN_EFAIL;
    }
    fchmod(fd, 0644);
    close(fd);
    o->open = true;
    return BN_OK;
}

bn_result out_file_check(const char *path, bool overwrite)
{
    if (!path || !*path) {
        log_error("empty output path");
        return BN_EINPUT;
    }
    struct stat st;
    if (stat(path, &st) == 0) {
        if (S_ISDIR(st.st_mode)) {
            log_error("%s: is a folder", path);
            return BN_EINPUT;
        }
        if (!overwrite) {
            log_error("%s: exists (use --force to overwrite)", path);
            return BN_EINPUT;
        }
    }
    char dir[2048];
    path_dirname(path, dir, sizeof dir);
    if (stat(dir, &st) != 0 || !S_ISDIR(st.st_mode)) {
        log_error("%s: folder %s does not exist", path, dir);
        return BN_EINPUT;
    }
    return BN_OK;
}

bn_result out_file_commit(out_file *o)
{
    if (!o->open) return BN_EFAIL;
    int fd = open(o->tmp_path, O_RDONLY);
    if (fd >= 0) {
        fsync(fd);
        close(fd);
    }
    if (rename(o->tmp_path, o->path) != 0) {
        log_error("%s: cannot rename into place: %s", o->path, strerror(errno));
        out_file_abort(o);
        return BN_EFAIL;
    }
    o->open = false;
    return BN_OK;
}

void out_file_abort(out_file *o)
{
    if (o->open) unlink(o->tmp_path);
    o->open = false;
}

bn_result file_write_atomic(const char *path, const void *data, size_t size, bool overwrite)
{
    out_file o;
    bn_result r = out_file_begin(&o, path, overwrite);
    if (r) return r;
    FILE *f = fopen(o.tmp_path, "wb");
    bool ok = f && fwrite(data, 1, size, f) == size;
    if (f && fclose(f) != 0) ok = false;
    if (!ok) {
        log_error("%s: write failed: %s", path, strerror(errno));
        out_file_abort(&o);
        return BN_EFAIL;
    }
    return out_file_commit(&o);
}

void path_dirname(const char *path, char *out, size_t cap)
{
    const char *slash = strrchr(path, '/');
    if (!slash) {
        snprintf(out, cap, ".");
    } else if (slash == path) {
        snprintf(out, cap, "/");
    } else {
        snprintf(out, cap, "%.*s", (int)(slash - path), path);
    }
}

const char *path_basename(const char *path)
{
    const char *slash = strrchr(path, '/');
    return slash ? slash + 1 : path;
}

const char *path_extension(const char *path)
{
    const char *base = path_basename(path);
    const char *dot = strrchr(base, '.');
    return (dot && dot != base) ? dot : "";
}

bool path_has_extension(const char *path, const char *ext)
{
    return strcasecmp(path_extension(path), ext) == 0;
}

void path_replace_extension(const char *path, const char *ext, char *out, size_t cap)
{
    size_t stem = strlen(path) - strlen(path_extension(path));
    snprintf(out, cap, "%.*s%s", (int)stem, path, ext);
}

bool parse_int(const char *s, long lo, long hi, long *out)
{
    if (!s || !*s) return false;
    char *end;
    errno = 0;
    long v = strtol(s, &end, 10);
    if (errno || *end || v < lo || v > hi) return false;
    *out = v;
    return true;
}

bool parse_float(const char *s, double lo, double hi, double *out)
{
    if (!s || !*s) return false;
    char *end;
    errno = 0;
    double v = strtod(s, &end);
    if (errno || *end || !isfinite(v) || v < lo || v > hi) return false;
    *out = v;
    return true;
}

bool parse_floats(const char *s, int n, double *out)
{
    if (!s) return false;
    const char *p = s;
    for (int i = 0; i < n; i++) {
        char *end;
        errno = 0;
        double v = strtod(p, &end);
        if (end == p || errno || !isfinite(v)) return false;
        out[i] = v;
        p = end;
        if (i + 1 < n) {
            if (*p != ',') return false;
            p++;
        }
    }
    return *p == 0;
}

void progress_begin(progress *p, const char *what, uint64_t total)
{
    memset(p, 0, sizeof *p);
    p->what = what;
    p->total = total ? total : 1;
    p->start_s = p->last_print_s = time_now_s();
    p->tty = isatty(fileno(stderr));
}

static void fmt_duration(double s, char *out, size_t cap)
{
    if (s < 60) snprintf(out, cap, "%.1fs", s);
    else if (s < 3600) snprintf(out, cap, "%dm%02ds", (int)s / 60, (int)s % 60);
    else snprintf(out, cap, "%dh%02dm", (int)s / 3600, ((int)s / 60) % 60);
}

void progress_update(progress *p, uint64_t done)
{
    double now = time_now_s();
    if (now - p->last_print_s < (p->tty ? 0.1 : 5.0)) return;
    if (!p->tty && !log_is_verbose()) return;
    p->last_print_s = now;
    double frac = (double)done / (double)p->total;
    if (frac > 1) frac = 1;
    double elapsed = now - p->start_s;
    char eta[32] = "?";
    if (frac > 0.001) fmt_duration(elapsed * (1 - frac) / frac, eta, sizeof eta);
    char el[32];
    fmt_duration(elapsed, el, sizeof el);
    fprintf(stderr, "%s%s: %5.1f%% (%llu/%llu) %s elapsed, ETA %s%s", p->tty ? "\r" : "", p->what, 100 * frac,
            (unsigned long long)done, (unsigned long long)p->total, el, eta, p->tty ? "\033[K" : "\n");
    p->printed = true;
}

void progress_end(progress *p)
{
    if (p->printed && p->tty) {
        char el[32];
        fmt_duration(time_now_s() - p->start_s, el, sizeof el);
        fprintf(stderr, "\r%s: done in %s\033[K\n", p->what, el);
    }
}
