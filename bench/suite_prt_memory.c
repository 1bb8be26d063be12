// Suite prt_memory (issue 15, "memory at scale"): the peak resident memory of a whole `bounce bake` (scene load,
// bake mesh, BVH, bake, cache write) against the analytic sum of what a bake must hold: transport + BVH + mesh
// (prt_data_transport_bytes, rt_bvh_stats.total_bytes, prt_mesh_bytes, all reported by the bake's --json).
//
// Each bake runs as its own `bounce` process (fork + exec of the bounce binary next to bounce_bench, or
// $BOUNCE_BIN), so that no peak mixes with the bench's own memory or another bake's. The peak is the child's VmHWM
// (/proc/self/status), which the bake reports in its JSON (peak_rss_bytes) after writing the cache: VmHWM belongs
// to the process image and starts afresh at exec. wait4's ru_maxrss is not used: Linux folds the forked copy of
// the parent's pages (the bench, with its Vulkan device) into it at exec (fs/exec.c, exec_mmap), so it would
// report the bench's peak for every small bake. A tiny bake (the built-in Cornell box unsubdivided, a few hundred
// vertices) measures the process's fixed part (binary, libraries, the Vulkan instance and lavapipe's device; the
// CPU path opens one too), reported next to the ratio so that the part a bake's size controls reads apart from it.
//
// Settings: order 3, 64 rays, shadowed, --max-edge 0 (the 1M triangles as they are: 528,291 vertices). The memory
// does not depend on the ray count (no array is sized by it), so 64 rays keep the 1M-triangle bake at about a
// minute on the 2-core machine while every buffer is its real size; order 3 is the renderer's default without a
// map. Paths: cpu, gpu and auto (the default, which on a CPU device opens it, picks the CPU path and closes it before
// the bake). Smoke: prt-object, 16 rays.
#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include "core/util.h"
#include "harness.h"

// The bounce binary: $BOUNCE_BIN, else the one next to this executable (both are built into the build folder).
static bool bounce_binary(char *out, size_t cap)
{
    const char *env = getenv("BOUNCE_BIN");
    if (env && *env) {
        snprintf(out, cap, "%s", env);
        return access(out, X_OK) == 0;
    }
    char self[PATH_MAX];
    ssize_t n = readlink("/proc/self/exe", self, sizeof self - 1);
    if (n <= 0) return false;
    self[n] = 0;
    char *slash = strrchr(self, '/');
    if (!slash) return false;
    slash[1] = 0;
    size_t len = strlen(self);
    if (len + sizeof "bounce" > cap) return false;
    memcpy(out, self, len);
    memcpy(out + len, "bounce", sizeof "bounce");
    return access(out, X_OK) == 0;
}

// Runs argv (argv[0] a path) with stdout into json[cap]; returns the exit status, -1 when it could not run.
static int run_child(char *const argv[], char *json, size_t cap, double *wall_s)
{
    int fd[2];
    if (pipe(fd)) return -1;
    double t0 = time_now_s();
    pid_t pid = fork();
    if (pid < 0) {
        close(fd[0]), close(fd[1]);
        return -1;
    }
    if (pid == 0) {
        dup2(fd[1], STDOUT_FILENO);
        close(fd[0]), close(fd[1]);
        execv(argv[0], argv);
        _exit(127);
    }
    close(fd[1]);
    size_t len = 0;
    for (;;) {
        ssize_t got = read(fd[0], json + len, cap - 1 - len);
        if (got < 0 && errno == EINTR) continue;
        if (got <= 0) break;
        len += (size_t)got;
        if (len + 1 >= cap) len = 0; // only the last object matters; a runaway output is dropped
    }
    json[len] = 0;
    close(fd[0]);
    int status = 0;
    while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {}
    *wall_s = time_now_s() - t0;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// A number field of the bake's one-line JSON, NAN when absent.
static double json_field(const char *json, const char *key)
{
    char pat[64];
    snprintf(pat, sizeof pat, "\"%s\":", key);
    const char *p = strstr(json, pat);
    return p ? strtod(p + strlen(pat), NULL) : NAN;
}

typedef struct mem_bake {
    double peak, mesh, bvh, transport, wall_s; // bytes, seconds
    double vertices, triangles;
} mem_bake;

static bool bake_child(const char *bin, const char *scene, const char *path, const char *order, const char *rays, mem_bake *out)
{
    char tmp[] = "/tmp/bounce-prt-memory-XXXXXX";
    int tfd = mkstemp(tmp);
    if (tfd < 0) return false;
    close(tfd);
    char *argv[] = {(char *)bin, "bake", (char *)scene, "--order", (char *)order, "--rays", (char *)rays, "--max-edge", "0",
                    "--transport", "shadowed", "--bake-on", (char *)path, "--out", tmp, "--force", "--json", NULL};
    static char json[1 << 16];
    int rc = run_child(argv, json, sizeof json, &out->wall_s);
    unlink(tmp);
    out->peak = json_field(json, "peak_rss_bytes"), out->mesh = json_field(json, "mesh_bytes");
    out->bvh = json_field(json, "bvh_bytes"), out->transport = json_field(json, "transport_bytes");
    out->vertices = json_field(json, "bake_vertices"), out->triangles = json_field(json, "triangles");
    return rc == 0 && isfinite(out->peak) && isfinite(out->mesh) && isfinite(out->bvh) && isfinite(out->transport);
}

static void memory_row(bench *b, const char *bin, const char *label, const char *scene, const char *path, const char *rays,
                       const mem_bake *fixed)
{
    mem_bake m = {0};
    bool ok = bake_child(bin, scene, path, "3", rays, &m);
    const double mib = 1.0 / (1024.0 * 1024.0);
    double need = m.mesh + m.bvh + m.transport, ratio = ok ? m.peak / need : NAN;
    double net = ok && fixed ? (m.peak - fixed->peak) / need : NAN;
    bench_begin(b, "prt_memory.bake");
    bench_param_str(b, "scene", label);
    bench_param_str(b, "bake_path", path);
    bench_param_num(b, "order", 3);
    bench_param_num(b, "rays_per_vertex", atof(rays));
    if (!ok) bench_failed(b, "the bake process failed or printed no memory fields");
    bench_param_num(b, "vertices", ok ? m.vertices : NAN);
    bench_param_num(b, "triangles", ok ? m.triangles : NAN);
    bench_param_num(b, "bake_wall_s", ok ? m.wall_s : NAN);
    bench_param_num(b, "mesh_mib", ok ? m.mesh * mib : NAN);
    bench_param_num(b, "bvh_mib", ok ? m.bvh * mib : NAN);
    bench_param_num(b, "transport_mib", ok ? m.transport * mib : NAN);
    bench_param_num(b, "budget_mib", ok ? need * mib : NAN);                  // transport + BVH + mesh
    bench_param_num(b, "child_peak_rss_mib", ok ? m.peak * mib : NAN);         // the bake process's VmHWM
    bench_param_num(b, "fixed_rss_mib", fixed ? fixed->peak * mib : NAN);      // the tiny bake's VmHWM
    bench_param_num(b, "peak_over_budget", ratio);                             // the figure (target <= 1.1)
    bench_param_num(b, "peak_less_fixed_over_budget", net);                    // the same without the fixed part
    bench_end(b);
    printf("  memory %-28s %s path: %8.0f vertices, peak %7.1f MiB (fixed %.1f) against transport %.1f + BVH %.1f + mesh %.1f "
           "= %.1f MiB: %.3fx (%.3fx less the fixed part), %.1f s\n",
           label, path, m.vertices, m.peak * mib, fixed ? fixed->peak * mib : NAN, m.transport * mib, m.bvh * mib, m.mesh * mib,
           need * mib, ratio, net, m.wall_s);
}

void bench_suite_prt_memory(bench *b)
{
    char bin[PATH_MAX];
    if (!bounce_binary(bin, sizeof bin)) {
        bench_begin(b, "prt_memory.bake");
        bench_failed(b, "no bounce binary next to bounce_bench (set BOUNCE_BIN)");
        bench_end(b);
        return;
    }
    const char *big = bench_shared(b, "gltf/MetalRoughSpheresNoTextures/glTF-Binary/MetalRoughSpheresNoTextures.glb");
    const char *scene = b->smoke || !big ? "prt-object" : big;
    const char *label = b->smoke || !big ? "prt-object" : "MetalRoughSpheresNoTextures";
    const char *rays = b->smoke ? "16" : "64";
    if (!b->smoke && !big) printf("  memory: the shared MetalRoughSpheresNoTextures is absent; prt-object instead\n");
    static const char *const paths[] = {"cpu", "gpu", "auto"}; // auto: the default (the CPU path on lavapipe)
    for (int i = 0; i < 3; i++) {
        mem_bake fixed = {0};
        bool have_fixed = bake_child(bin, "cornell", paths[i], "3", "16", &fixed);
        memory_row(b, bin, label, scene, paths[i], rays, have_fixed ? &fixed : NULL);
    }
}
