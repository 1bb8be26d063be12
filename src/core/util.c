#define _GNU_SOURCE // renameat2
#include "core/util.h"

#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <sys/resource.h>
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

uint64_t process_peak_rss_bytes(void)
{
    FILE *f = fopen("/proc/self/status", "r");
    char line[256];
    unsigned long long kib = 0;
    bool found = false;
    while (f && !found && fgets(line, sizeof line, f)) found = sscanf(line, "VmHWM: %llu kB", &kib) == 1;
    if (f) fclose(f);
    if (found) return (uint64_t)kib * 1024;
    struct rusage ru;
    return getrusage(RUSAGE_SELF, &ru) == 0 ? (uint64_t)ru.ru_maxrss * 1024 : 0;
}

bool file_exists(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0;
}

static const char *file_kind(mode_t m)
{
    return S_ISDIR(m) ? "a folder" : S_ISFIFO(m) ? "a named pipe" : S_ISCHR(m) ? "a character device" : S_ISBLK(m) ? "a block device"
         : S_ISSOCK(m) ? "a socket" : "not a plain file";
}

FILE *file_open_regular(const char *path, char *why, size_t cap)
{
    if (!path || !*path) {
        snprintf(why, cap, "empty file name");
        errno = ENOENT;
        return NULL;
    }
    // O_NONBLOCK: open() of a FIFO with no writer returns at once instead of waiting for one.
    int fd = open(path, O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY);
    if (fd < 0) {
        snprintf(why, cap, "%s", strerror(errno));
        return NULL;
    }
    struct stat st;
    if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
        if (fstat(fd, &st) == 0) snprintf(why, cap, "%s, not a regular file", file_kind(st.st_mode));
        else snprintf(why, cap, "%s", strerror(errno));
        close(fd);
        errno = EINVAL;
        return NULL;
    }
    int fl = fcntl(fd, F_GETFL);
    if (fl >= 0) fcntl(fd, F_SETFL, fl & ~O_NONBLOCK); // a regular file: ordinary blocking reads from here
    FILE *f = fdopen(fd, "rb");
    if (!f) {
        snprintf(why, cap, "%s", strerror(errno));
        close(fd);
    }
    return f;
}

bn_result file_open_read(const char *path, FILE **f)
{
    char why[128];
    *f = file_open_regular(path, why, sizeof why);
    if (*f) return BN_OK;
    if (errno == EINVAL) log_error("%s: %s", path && *path ? path : "''", why);
    else log_error("%s: cannot open: %s", path && *path ? path : "''", why);
    return BN_EINPUT;
}

bn_result file_read_all(const char *path, size_t max_bytes, uint8_t **data, size_t *size)
{
    *data = NULL;
    *size = 0;
    FILE *f;
    bn_result r = file_open_read(path, &f);
    if (r) return r;
    struct stat st;
    if (fstat(fileno(f), &st) != 0) {
        log_error("%s: cannot stat: %s", path, strerror(errno));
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

// The temporary's name: ".NAME.tmp.XXXXXX" with NAME cut so that the whole stays within NAME_MAX.
static bool tmp_name(const char *path, char *out, size_t cap)
{
    char dir[2048];
    path_dirname(path, dir, sizeof dir);
    int n = snprintf(out, cap, "%s/.%.200s.tmp.XXXXXX", dir, path_basename(path));
    return n > 0 && (size_t)n < cap;
}

bn_result out_file_begin(out_file *o, const char *path, bool overwrite)
{
    memset(o, 0, sizeof *o);
    bn_result r = out_file_check(path, overwrite);
    if (r) return r;
    struct stat st;
    o->existed = lstat(path, &st) == 0;
    o->overwrite = overwrite;
    snprintf(o->path, sizeof o->path, "%s", path);
    if (!tmp_name(path, o->tmp_path, sizeof o->tmp_path)) {
        log_error("%s: output path too long", path);
        return BN_EINPUT;
    }
    int fd = mkstemp(o->tmp_path);
    if (fd < 0) {
        char dir[2048];
        path_dirname(path, dir, sizeof dir);
        log_error("%s: cannot create a file in %s: %s", path, dir, strerror(errno));
        return BN_EFAIL;
    }
    fchmod(fd, 0644);
    close(fd);
    o->open = true;
    return BN_OK;
}

// Why `dir` (missing) cannot hold the output: the nearest folder above it that exists, and whether it is writable.
static void missing_folder(const char *path, const char *dir)
{
    char up[2048];
    snprintf(up, sizeof up, "%s", dir);
    struct stat st;
    for (int depth = 0; depth < 64; depth++) {
        char parent[2048];
        path_dirname(up, parent, sizeof parent);
        if (!strcmp(parent, up)) break;
        snprintf(up, sizeof up, "%s", parent);
        if (stat(up, &st) != 0) continue;
        if (S_ISDIR(st.st_mode) && access(up, W_OK) != 0 && errno == EROFS) {
            log_error("%s: folder %s does not exist, and %s is on a read-only file system", path, dir, up);
            return;
        }
        break;
    }
    log_error("%s: folder %s does not exist", path, dir);
}

bn_result out_file_check(const char *path, bool overwrite)
{
    if (!path || !*path) {
        log_error("empty output path");
        return BN_EINPUT;
    }
    const char *base = path_basename(path);
    if (!*base) {
        log_error("%s: names a folder, not a file", path);
        return BN_EINPUT;
    }
    if (strlen(base) > NAME_MAX) {
        log_error("%.60s...: file name too long (%zu bytes, at most %d)", path, strlen(base), NAME_MAX);
        return BN_EINPUT;
    }
    if (strlen(path) >= 4000) {
        log_error("%.60s...: path too long (%zu bytes, at most 3999)", path, strlen(path));
        return BN_EINPUT;
    }
    struct stat st;
    // lstat: a symbolic link is something the user made, even when it dangles.
    if (lstat(path, &st) == 0) {
        if (S_ISDIR(st.st_mode) || (S_ISLNK(st.st_mode) && stat(path, &st) == 0 && S_ISDIR(st.st_mode))) {
            log_error("%s: is a folder", path);
            return BN_EINPUT;
        }
        if (!overwrite) {
            log_error("%s: exists%s (use --force to overwrite)", path, S_ISLNK(st.st_mode) ? " (a symbolic link)" : "");
            return BN_EINPUT;
        }
    }
    char dir[2048];
    path_dirname(path, dir, sizeof dir);
    if (stat(dir, &st) != 0) {
        if (errno == ENOENT) missing_folder(path, dir);
        else log_error("%s: folder %s: %s", path, dir, strerror(errno));
        return BN_EINPUT;
    }
    if (!S_ISDIR(st.st_mode)) {
        log_error("%s: %s is not a folder", path, dir);
        return BN_EINPUT;
    }
    // Can a file be made there? Try (a read-only file system, a full inode table, permissions for non-root users).
    char probe[4096];
    if (!tmp_name(path, probe, sizeof probe)) {
        log_error("%s: output path too long", path);
        return BN_EINPUT;
    }
    int fd = mkstemp(probe);
    if (fd < 0) {
        log_error("%s: cannot write in folder %s: %s", path, dir, strerror(errno));
        return BN_EINPUT;
    }
    close(fd);
    unlink(probe);
    return BN_OK;
}

// rename, or without `overwrite` a rename that fails when the name exists (a racing writer's file stays).
static int rename_into_place(const char *from, const char *to, bool overwrite)
{
    if (overwrite) return rename(from, to);
    int rc = renameat2(AT_FDCWD, from, AT_FDCWD, to, RENAME_NOREPLACE);
    if (rc != 0 && (errno == EINVAL || errno == ENOSYS)) { // a file system without RENAME_NOREPLACE
        struct stat st;
        if (lstat(to, &st) == 0) {
            errno = EEXIST;
            return -1;
        }
        rc = rename(from, to);
    }
    return rc;
}

bn_result out_file_commit(out_file *o)
{
    if (!o->open) return BN_EFAIL;
    int fd = open(o->tmp_path, O_RDONLY);
    if (fd >= 0) {
        fsync(fd);
        close(fd);
    }
    if (rename_into_place(o->tmp_path, o->path, o->overwrite) != 0) {
        if (errno == EEXIST) log_error("%s: appeared while it was being written (use --force to overwrite)", o->path);
        else log_error("%s: cannot rename into place: %s", o->path, strerror(errno));
        out_file_abort(o);
        return errno == EEXIST ? BN_EINPUT : BN_EFAIL;
    }
    o->open = false;
    return BN_OK;
}

bn_result out_file_commit_set(out_file *set, int n)
{
    for (int i = 0; i < n; i++) {
        bn_result r = out_file_commit(&set[i]);
        if (!r) continue;
        for (int k = 0; k < i; k++) // undo: remove what this set put in place (a replaced file cannot come back)
            if (!set[k].existed) unlink(set[k].path);
        for (int k = i + 1; k < n; k++) out_file_abort(&set[k]);
        return r;
    }
    return BN_OK;
}

bn_result out_file_not_input(const char *out, const char *input)
{
    struct stat a, b;
    if (!out || !input || stat(out, &a) != 0 || stat(input, &b) != 0) return BN_OK;
    if (a.st_dev != b.st_dev || a.st_ino != b.st_ino) return BN_OK;
    log_error("%s: is also an input of this command (%s); choose another output", out, input);
    return BN_EINPUT;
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

static double progress_now(const progress *p) { return p->clock ? p->clock(p->clock_user) : time_now_s(); }

void progress_begin_clock(progress *p, const char *what, uint64_t total, double (*clock)(void *user), void *clock_user)
{
    memset(p, 0, sizeof *p);
    p->what = what;
    p->total = total ? total : 1;
    p->clock = clock, p->clock_user = clock_user;
    p->start_s = p->last_print_s = p->now_t = progress_now(p);
    p->tty = isatty(fileno(stderr));
}

void progress_begin(progress *p, const char *what, uint64_t total) { progress_begin_clock(p, what, total, NULL, NULL); }

static void progress_note(progress *p, double now, double frac)
{
    if (frac > 1) frac = 1;
    if (frac < p->now_f) frac = p->now_f;
    p->now_t = now, p->now_f = frac;
    if (frac > 0 && !p->first_f) p->first_t = now, p->first_f = frac;
}

// The remaining fraction at the rate since the first update with a fraction above 0. The time before it (a pilot,
// which reports nothing until the first batch of the first pass; a first dispatch's compile; a first batch that pays
// more than its share) is not the work's rate; everything after it is averaged, so that batches of unequal cost (the
// GPU bake takes its batches from 8 slices of the mesh in turn, and a slice under an overhang costs less per vertex)
// do not swing the estimate (a rate from the latest quarter of the time was tried: on the real GPU bakes it followed
// those swings, 26-94 % off; docs/prt.md "ETA"). Before a second update: elapsed / f.
double progress_eta_s(const progress *p)
{
    double f = p->now_f, t = p->now_t;
    if (f <= 0) return -1;
    if (f >= 1) return 0;
    double rt = p->start_s, rf = 0;
    if (p->first_f > 0 && p->first_f < f && p->first_t < t) rt = p->first_t, rf = p->first_f;
    if (t <= rt) return -1;
    return (1 - f) * (t - rt) / (f - rf);
}

static void fmt_duration(double s, char *out, size_t cap)
{
    if (s < 60) snprintf(out, cap, "%.1fs", s);
    else if (s < 3600) snprintf(out, cap, "%dm%02ds", (int)s / 60, (int)s % 60);
    else snprintf(out, cap, "%dh%02dm", (int)s / 3600, ((int)s / 60) % 60);
}

static void progress_print(progress *p, double frac, const char *counts)
{
    double now = progress_now(p);
    progress_note(p, now, frac);
    if (now - p->last_print_s < (p->tty ? 0.1 : 5.0)) return;
    if (!p->tty && !log_is_verbose()) return;
    p->last_print_s = now;
    double elapsed = now - p->start_s, left = progress_eta_s(p);
    char eta[32] = "?";
    if (left >= 0) fmt_duration(left, eta, sizeof eta);
    char el[32];
    fmt_duration(elapsed, el, sizeof el);
    fprintf(stderr, "%s%s: %5.1f%%%s %s elapsed, ETA %s%s", p->tty ? "\r" : "", p->what, 100 * p->now_f, counts, el, eta,
            p->tty ? "\033[K" : "\n");
    p->printed = true;
}

void progress_update(progress *p, uint64_t done)
{
    char counts[64];
    snprintf(counts, sizeof counts, " (%llu/%llu)", (unsigned long long)done, (unsigned long long)p->total);
    progress_print(p, (double)done / (double)p->total, counts);
}

void progress_update_fraction(progress *p, double fraction) { progress_print(p, fraction, ""); }

void progress_end(progress *p)
{
    if (p->printed && p->tty) {
        char el[32];
        fmt_duration(progress_now(p) - p->start_s, el, sizeof el);
        fprintf(stderr, "\r%s: done in %s\033[K\n", p->what, el);
    }
}
