#include "harness.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "core/util.h"

// Ascending, with every NaN after every number (so that the order is total even if one slips through).
static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    if (isnan(x) || isnan(y)) return isnan(x) - isnan(y);
    return x < y ? -1 : x > y;
}

void bench_stats_of(double *v, int n, bench_stats *s)
{
    memset(s, 0, sizeof *s);
    // The finite samples to the front (in their order), the others after them.
    int k = 0;
    for (int i = 0; i < n; i++)
        if (isfinite(v[i])) {
            double t = v[k];
            v[k++] = v[i], v[i] = t;
        }
    s->n = k;
    s->invalid = n > k ? n - k : 0;
    n = k;
    if (n <= 0) {
        s->median = s->p95 = s->min = s->mean = NAN;
        return;
    }
    qsort(v, (size_t)n, sizeof *v, cmp_double);
    s->min = v[0];
    s->median = n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
    int r = (int)ceil(0.95 * n) - 1; // nearest-rank 95th percentile
    s->p95 = v[r < 0 ? 0 : r >= n ? n - 1 : r];
    double sum = 0;
    for (int i = 0; i < n; i++) sum += v[i];
    s->mean = sum / n;
}

// Peak resident memory per measurement (Linux): writing "5" to /proc/self/clear_refs resets VmHWM to the current
// resident size (proc(5)); VmHWM in /proc/self/status is then the peak since the reset.
static double rss_max_seen; // the largest peak read before a reset: the process's peak once the run has reset it

static double rss_hwm_mib(void);

static bool rss_reset(void)
{
    double now = rss_hwm_mib();
    if (now > rss_max_seen) rss_max_seen = now;
    FILE *f = fopen("/proc/self/clear_refs", "w");
    if (!f) return false;
    bool ok = fputs("5", f) >= 0;
    return fclose(f) == 0 && ok;
}

static double rss_hwm_mib(void)
{
    FILE *f = fopen("/proc/self/status", "r");
    if (!f) return NAN;
    char line[256];
    double kib = NAN;
    while (fgets(line, sizeof line, f))
        if (!strncmp(line, "VmHWM:", 6)) kib = strtod(line + 6, NULL);
    fclose(f);
    return kib / 1024.0;
}

void bench_begin(bench *b, const char *name)
{
    json_object_begin(b->json);
    json_kstring(b->json, "name", name);
    b->measurements++;
}

void bench_param_str(bench *b, const char *key, const char *value) { json_kstring(b->json, key, value); }
void bench_param_num(bench *b, const char *key, double value) { json_knumber(b->json, key, value); }

void bench_stats_write(bench *b, const char *key, const bench_stats *s)
{
    json_key(b->json, key);
    json_object_begin(b->json);
    json_knumber(b->json, "median", s->median);
    json_knumber(b->json, "p95", s->p95);
    json_knumber(b->json, "min", s->min);
    json_knumber(b->json, "mean", s->mean);
    json_kint(b->json, "n", s->n);
    json_kint(b->json, "invalid", s->invalid);
    json_object_end(b->json);
}

void bench_samples(bench *b, const char *key, double *samples, int n)
{
    if (n > 0 && bench_fault("stats.nan")) samples[n / 2] = NAN; // a timestamp that was never written
    bench_stats s;
    bench_stats_of(samples, n, &s);
    bench_stats_write(b, key, &s);
}

void bench_failed(bench *b, const char *why)
{
    json_kbool(b->json, "failed", true);
    json_kstring(b->json, "failure", why);
    b->failures++;
    printf("  FAILED: %s\n", why);
}

void bench_end(bench *b)
{
    if (b->rss_per_measurement) {
        json_knumber(b->json, "peak_rss_mib", rss_hwm_mib());
        rss_reset();
    }
    json_object_end(b->json);
}

double bench_peak_rss_mib(void)
{
    // getrusage's ru_maxrss follows VmHWM, which the resets lower: keep the largest seen.
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    double now = rss_hwm_mib(), ru_mib = (double)ru.ru_maxrss / 1024.0;
    return fmax(fmax(rss_max_seen, ru_mib), isfinite(now) ? now : 0);
}

bool bench_fault(const char *point)
{
    const char *list = getenv("BOUNCE_BENCH_FAULT");
    size_t len = strlen(point);
    for (const char *p = list; p && *p;) {
        size_t n = strcspn(p, ",");
        if (n == len && !strncmp(p, point, n)) return true;
        p += n + (p[n] == ',');
    }
    return false;
}

const char *bench_shared(const bench *b, const char *rel)
{
    static char buf[4][4096];
    static int slot;
    if (!b->shared) return NULL;
    char *p = buf[slot++ % 4];
    snprintf(p, 4096, "%s/%s", b->shared, rel);
    return file_exists(p) ? p : NULL;
}

typedef struct suite {
    const char *name;
    void (*run)(bench *b);
    const char *description;
} suite;
#define X_ENTRY(name, fn, desc) {#name, fn, desc},
static const suite suites[] = {BENCH_SUITES(X_ENTRY)};
#undef X_ENTRY
#define SUITE_COUNT (int)(sizeof suites / sizeof *suites)

static void git_commit(char *out, size_t cap)
{
    snprintf(out, cap, "unknown");
    char cmd[4200];
    snprintf(cmd, sizeof cmd, "git -C '%s' rev-parse --short=12 HEAD 2>/dev/null", BOUNCE_SOURCE_DIR);
    FILE *p = popen(cmd, "r");
    if (!p) return;
    char line[128];
    if (fgets(line, sizeof line, p)) {
        line[strcspn(line, "\r\n")] = 0;
        if (*line) snprintf(out, cap, "%.40s", line);
    }
    pclose(p);
    snprintf(cmd, sizeof cmd, "git -C '%s' status --porcelain --untracked-files=no 2>/dev/null | head -1", BOUNCE_SOURCE_DIR);
    p = popen(cmd, "r");
    if (p && fgets(line, sizeof line, p) && *line) strncat(out, "-dirty", cap - strlen(out) - 1);
    if (p) pclose(p);
}

static void usage(void)
{
    printf("usage: bounce_bench [--suite NAME[,NAME...]] [--out DIR] [--frames N] [--warmup N] [--size WxH]\n"
           "                    [--device N|NAME] [--smoke] [--list]\n"
           "--smoke: 3 frames after 1 of warm-up, small problems, 160x90 unless --size is given.\n"
           "Runs benchmark suites and writes one JSON file per run into DIR (default out/bench).\n"
           "Timings are reported as median, p95 and min of N measured frames after a warm-up; GPU time comes\n"
           "from timestamps and wall time from submit to fence (on lavapipe the two can disagree).\n");
}

// Options into *b, *out_dir, *which and *device: -1 to go on, else the exit code (0 after --help or --list).
static int parse_args(int argc, char **argv, bench *b, const char **out_dir, const char **which, const char **device)
{
    bool sized = false;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        long n;
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            usage();
            return 0;
        } else if (!strcmp(a, "--list")) {
            for (int s = 0; s < SUITE_COUNT; s++) printf("%-12s %s\n", suites[s].name, suites[s].description);
            return 0;
        } else if (!strcmp(a, "--smoke")) {
            b->smoke = true;
        } else if (!strcmp(a, "--out") && v) {
            *out_dir = v, i++;
        } else if (!strcmp(a, "--suite") && v) {
            *which = v, i++;
        } else if (!strcmp(a, "--device") && v) {
            *device = v, i++;
        } else if (!strcmp(a, "--frames") && v && parse_int(v, 1, 100000, &n)) {
            b->frames = (int)n, i++;
        } else if (!strcmp(a, "--warmup") && v && parse_int(v, 0, 100000, &n)) {
            b->warmup = (int)n, i++;
        } else if (!strcmp(a, "--size") && v && sscanf(v, "%ux%u", &b->width, &b->height) == 2 && b->width && b->height &&
                   b->width <= 16384 && b->height <= 16384) {
            sized = true, i++;
        } else {
            log_error("bounce_bench: bad option '%s'%s%s (see --help)", a, v ? " " : "", v ? v : "");
            return 2;
        }
    }
    if (b->smoke) {
        b->frames = 3;
        b->warmup = 1;
        if (!sized) b->width = 160, b->height = 90;
    }
    return -1;
}

// The run's header fields: commit, date, device, threads, frame counts, whether peak RSS is per row.
static void write_header(json_writer *j, bench *b, const gpu_context *ctx, const char *commit, const char *dev, time_t now)
{
    json_kstring(j, "bounce_bench", "1");
    json_kstring(j, "git_commit", commit);
    char date[32];
    strftime(date, sizeof date, "%Y-%m-%dT%H:%M:%SZ", gmtime(&now));
    json_kstring(j, "date", date);
    json_key(j, "device");
    json_object_begin(j);
    json_kstring(j, "name", ctx->props.deviceName);
    json_kstring(j, "type", gpu_device_type_string(ctx->props.deviceType));
    json_kstring(j, "driver", ctx->driver.driverName);
    json_kstring(j, "driver_info", ctx->driver.driverInfo);
    char api[32];
    snprintf(api, sizeof api, "%u.%u.%u", VK_API_VERSION_MAJOR(ctx->props.apiVersion), VK_API_VERSION_MINOR(ctx->props.apiVersion),
             VK_API_VERSION_PATCH(ctx->props.apiVersion));
    json_kstring(j, "vulkan", api);
    json_kstring(j, "description", dev);
    json_object_end(j);
    json_kint(j, "cpu_count", sysconf(_SC_NPROCESSORS_ONLN));
    const char *lp = getenv("LP_NUM_THREADS");
    json_kstring(j, "lp_num_threads", lp ? lp : "");
    json_kint(j, "frames", b->frames);
    json_kint(j, "warmup", b->warmup);
    json_kbool(j, "smoke", b->smoke);
    b->rss_per_measurement = rss_reset() && isfinite(rss_hwm_mib());
    json_kbool(j, "peak_rss_per_measurement", b->rss_per_measurement);
}

// Every suite asked for (all when which is NULL), each as an object with its rows.
static void run_suites(bench *b, const char *which)
{
    for (int s = 0; s < SUITE_COUNT; s++) {
        if (which) {
            bool want = false;
            for (const char *p = which; *p;) {
                size_t len = strcspn(p, ",");
                want |= strlen(suites[s].name) == len && !strncmp(suites[s].name, p, len);
                p += len + (p[len] == ',');
            }
            if (!want) continue;
        }
        printf("suite %s: %s\n", suites[s].name, suites[s].description);
        json_key(b->json, suites[s].name);
        json_object_begin(b->json);
        json_kstring(b->json, "description", suites[s].description);
        json_key(b->json, "results");
        json_array_begin(b->json);
        if (b->rss_per_measurement) rss_reset(); // the first row's peak: from the suite's start
        struct timespec t0, t1;
        clock_gettime(CLOCK_MONOTONIC, &t0);
        suites[s].run(b);
        clock_gettime(CLOCK_MONOTONIC, &t1);
        json_array_end(b->json);
        double wall_s = (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec);
        json_knumber(b->json, "suite_wall_s", wall_s); // the whole suite, set-up and references included
        printf("suite %s: %.1f s\n", suites[s].name, wall_s);
        json_object_end(b->json);
    }
}

int main(int argc, char **argv)
{
    const char *out_dir = "out/bench", *which = NULL, *device = NULL;
    bench b = {.frames = 20, .warmup = 3, .width = 640, .height = 360};
    int rc = parse_args(argc, argv, &b, &out_dir, &which, &device);
    if (rc >= 0) return rc;
    for (const char *p = which; p && *p;) {
        size_t len = strcspn(p, ",");
        bool found = false;
        for (int s = 0; s < SUITE_COUNT; s++) found |= strlen(suites[s].name) == len && !strncmp(suites[s].name, p, len);
        if (!found) {
            log_error("bounce_bench: unknown suite '%.*s' (see --list)", (int)len, p);
            return 2;
        }
        p += len + (p[len] == ',');
    }
    struct stat st;
    if (stat(out_dir, &st) != 0 || !S_ISDIR(st.st_mode)) {
        log_error("bounce_bench: output folder %s does not exist", out_dir);
        return 2;
    }
    b.shared = getenv("BOUNCE_SHARED_DATA");
    if (!b.shared) b.shared = BOUNCE_SHARED_DATA_DIR;
    if (!file_exists(b.shared)) b.shared = NULL;

    gpu_context ctx;
    if (gpu_context_init(&ctx, &(gpu_context_desc){.app_name = "bounce_bench", .device = device}) != BN_OK) return 1;
    b.ctx = &ctx;
    char commit[96], dev[512], stamp[32], path[4300];
    git_commit(commit, sizeof commit);
    gpu_describe(&ctx, dev, sizeof dev);
    time_t now = time(NULL);
    strftime(stamp, sizeof stamp, "%Y%m%d-%H%M%S", gmtime(&now));
    snprintf(path, sizeof path, "%s/bench-%s-%s%s.json", out_dir, stamp, commit, b.smoke ? "-smoke" : "");
    out_file of;
    if (out_file_begin(&of, path, false)) {
        gpu_context_finish(&ctx);
        return 2;
    }
    FILE *f = fopen(of.tmp_path, "w");
    if (!f) {
        log_error("%s: cannot write", of.tmp_path);
        out_file_abort(&of);
        gpu_context_finish(&ctx);
        return 1;
    }
    json_writer j;
    json_begin(&j, f, true);
    b.json = &j;
    json_object_begin(&j);
    write_header(&j, &b, &ctx, commit, dev, now);
    json_key(&j, "suites");
    json_object_begin(&j);
    printf("device: %s\ncommit: %s\n", dev, commit);
    run_suites(&b, which);
    json_object_end(&j);
    json_knumber(&j, "process_peak_rss_mib", bench_peak_rss_mib()); // once per run: the whole process
    json_kint(&j, "failed_measurements", b.failures);
    json_object_end(&j);
    json_end(&j);
    bool ok = fclose(f) == 0;
    gpu_context_finish(&ctx);
    if (!ok || out_file_commit(&of)) {
        free(b.charts);
        return 1;
    }
    printf("wrote %s (%d measurements, %d failed)\n", path, b.measurements, b.failures);
    path[strlen(path) - strlen(".json")] = 0;
    bench_charts_write(&b, path);
    return b.failures ? 1 : 0; // the JSON has every row, the failed ones marked
}
