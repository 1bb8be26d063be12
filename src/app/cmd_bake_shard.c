// bounce bake --shard / --merge (cmd_bake_shard.h; the part format and the merge: src/prt/prt_part.h).
#include "app/cmd_bake_shard.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "app/app.h"
#include "core/json.h"
#include "core/util.h"
#include "passes/prt_bake.h"
#include "prt/prt_part.h"

// An environment variable holding a whole number in [lo, hi]: 1 (set, *out), 0 (unset or empty), -1 (set to
// something else; one error line).
static int env_number(const char *name, long lo, long hi, long *out)
{
    const char *v = getenv(name);
    if (!v || !*v) return 0;
    if (parse_int(v, lo, hi, out)) return 1;
    log_error("bake --shard auto: %s=%s is not a number in %ld .. %ld", name, v, lo, hi);
    return -1;
}

// The index and count from Slurm job arrays, Kubernetes Indexed Jobs or GNU parallel, in that order; the count from
// the engine where it has one (Slurm), else BOUNCE_SHARD_COUNT or `given` (auto/N, > 0).
static bool shard_from_env(long given, uint32_t *index, uint32_t *count)
{
    const long big = 1l << 30;
    long id, lo = 0, hi, n = given, c;
    int r;
    const char *engine = NULL;
    if ((r = env_number("SLURM_ARRAY_TASK_ID", 0, big, &id))) {
        engine = "SLURM_ARRAY_TASK_ID";
        int rmin = env_number("SLURM_ARRAY_TASK_MIN", 0, big, &lo), rmax = env_number("SLURM_ARRAY_TASK_MAX", 0, big, &hi);
        int rc = env_number("SLURM_ARRAY_TASK_COUNT", 1, big, &c);
        if (rmin < 0 || rmax < 0 || rc < 0) return false;
        if (rmin == 0) lo = 0;
        if (rmin > 0 && rmax > 0 && rc > 0 && c != hi - lo + 1) {
            log_error("bake --shard auto: the Slurm array %ld-%ld has %ld tasks, not one per index: use --array=0-%ld without a step",
                      lo, hi, c, c - 1);
            return false;
        }
        if (!n) n = rc > 0 ? c : rmin > 0 && rmax > 0 ? hi - lo + 1 : 0;
        id -= lo;
    } else if ((r = env_number("JOB_COMPLETION_INDEX", 0, big, &id))) {
        engine = "JOB_COMPLETION_INDEX";
    } else if ((r = env_number("PARALLEL_SEQ", 1, big, &id))) {
        engine = "PARALLEL_SEQ";
        id -= 1; // GNU parallel counts jobs from 1
    }
    if (r < 0) return false;
    if (!engine) {
        log_error("bake --shard auto: no shard index in the environment (SLURM_ARRAY_TASK_ID, JOB_COMPLETION_INDEX or PARALLEL_SEQ); "
                  "give --shard i/n");
        return false;
    }
    if (!n && (r = env_number("BOUNCE_SHARD_COUNT", 1, big, &n)) <= 0) {
        if (r == 0)
            log_error("bake --shard auto: %s gives the index but not the count: set BOUNCE_SHARD_COUNT or give --shard auto/N", engine);
        return false;
    }
    if (id < 0 || id >= n) {
        log_error("bake --shard auto: %s gives shard %ld, outside 0 .. %ld of %ld shards", engine, id, n - 1, n);
        return false;
    }
    *index = (uint32_t)id, *count = (uint32_t)n;
    return true;
}

bool bake_shard_parse(const char *spec, uint32_t *index, uint32_t *count)
{
    const long big = 1l << 30;
    char head[32];
    const char *slash = strchr(spec, '/');
    size_t hl = slash ? (size_t)(slash - spec) : strlen(spec);
    long i = 0, n = 0;
    bool ok = hl < sizeof head;
    if (ok) memcpy(head, spec, hl), head[hl] = 0;
    bool is_auto = ok && !strcmp(head, "auto");
    if (ok && slash) ok = parse_int(slash + 1, 0, big, &n);
    if (ok && !is_auto) ok = slash && parse_int(head, 0, big, &i);
    if (!ok) {
        log_error("bake: --shard %s: expected i/n (shard i of n, counted from 0), auto or auto/n", spec);
        return false;
    }
    if (slash && n == 0) {
        log_error("bake: --shard %s: the shard count must be at least 1", spec);
        return false;
    }
    if (is_auto) return shard_from_env(n, index, count);
    if (i >= n) {
        log_error("bake: --shard %s: the shard index must be below the count (0 .. %ld)", spec, n - 1);
        return false;
    }
    *index = (uint32_t)i, *count = (uint32_t)n;
    return true;
}

// The merged previous round a gather round's shards read: every vertex of pass b - 1 of this very bake.
static bn_result read_previous(const char *path, const scene *sc, const prt_settings *s, prt_part *prev)
{
    char why[256];
    prt_cache_status st = prt_part_read(path, prev, why, sizeof why);
    if (st != PRT_CACHE_OK) {
        log_error("bake: --previous %s: %s (%s)", path, st == PRT_CACHE_MISSING ? "no such round file" : "damaged", why);
        return BN_EINPUT;
    }
    const prt_settings *p = &prev->data.settings;
    const char *bad = prev->count != 1 ? "is one part of a round, not the merged round (bake --merge its parts first)"
                      : prev->data.scene_hash != sc->content_hash               ? "belongs to another scene"
                      : p->order != s->order || prt_settings_key(p) != prt_settings_key(s) ? "was baked with other settings"
                      : prev->pass >= s->bounces                                ? "is already the last round"
                                                                                : NULL;
    if (bad) {
        log_error("bake: --previous %s %s", path, bad);
        prt_part_free(prev);
        return BN_EINPUT;
    }
    return BN_OK;
}

static void print_shard(const scene *sc, const prt_settings *s, const prt_data *d, uint32_t index, uint32_t count, uint32_t first,
                        uint32_t end, int pass, const prt_bake_stats *st, const char *out, bool json)
{
    if (json) {
        json_writer j;
        json_begin(&j, stdout, false);
        json_object_begin(&j);
        json_kstring(&j, "scene", sc->name);
        json_kint(&j, "shard", index);
        json_kint(&j, "shards", count);
        json_kint(&j, "first_vertex", first);
        json_kint(&j, "end_vertex", end);
        json_kint(&j, "bake_vertices", d->mesh.vertex_count);
        json_kint(&j, "pass", pass);
        json_kint(&j, "rounds", s->bounces + 1);
        json_kstring(&j, "transport", prt_transport_name(s->transport));
        json_kint(&j, "order", s->order);
        json_knumber(&j, "bake_s", st->total_s);
        json_kint(&j, "rays_traced", (int64_t)st->rays);
        json_kstring(&j, "part", out);
        json_kstring(&j, "device", d->device);
        json_object_end(&j);
        json_end(&j);
        return;
    }
    printf("shard       %u of %u: vertices %u .. %u of %u (%s, order %d, pass %d of %d)\n", index, count, first, end,
           d->mesh.vertex_count, prt_transport_name(s->transport), s->order, pass, s->bounces);
    printf("bake        %.3f s; %.3g M rays\n", st->total_s, st->rays / 1e6);
    printf("part        %s\n", out);
}

static int shard_bake(gpu_context *ctx, const scene *sc, const prt_settings *s, const prt_bake_desc *how, uint32_t index, uint32_t count,
                      prt_part *prev, const char *out, bool json)
{
    prt_data d = {0};
    double t0 = time_now_s();
    bn_result r = prt_mesh_build(sc, prt_settings_edge_m(s, sc), s->max_vertices, &d.mesh);
    if (r) return exit_code(r);
    d.scene_hash = sc->content_hash;
    double mesh_s = time_now_s() - t0;
    if (prev->data.diffuse && (prev->mesh_hash != prt_mesh_hash(&d.mesh) || prev->data.mesh.vertex_count != d.mesh.vertex_count)) {
        log_error("bake: --previous was baked on another bake mesh (another bounce version or scene)");
        prt_data_free(&d);
        return EXIT_USAGE;
    }
    uint32_t first, end;
    prt_shard_range(d.mesh.vertex_count, index, count, &first, &end);
    int pass = prev->data.diffuse ? prev->pass + 1 : 0;
    prt_bake_desc desc = {.path = how->path, .threads = how->threads, .range_first = first, .range_end = end, .single_pass = true,
                          .pass = pass, .previous = prev->data.diffuse};
    prt_bake_stats st = {0};
    if (first < end) {
        r = prt_bake_mesh(ctx, s, &desc, &d, &st);
    } else { // more shards than vertices: an empty part, so that the set stays complete
        d.settings = *s, d.channels = prt_channels(s);
        if (!(r = prt_data_alloc(&d))) {
            if (prt_bake_path_resolve(ctx, how->path) == PRT_BAKE_CPU) snprintf(d.device, sizeof d.device, "%s", PRT_CPU_DEVICE);
            else gpu_describe(ctx, d.device, sizeof d.device);
        }
    }
    st.total_s += mesh_s;
    d.bake_s = st.total_s;
    if (!r) r = prt_part_write(out, &d, index, count, first, end, pass, g_cli.force);
    if (!r) print_shard(sc, s, &d, index, count, first, end, pass, &st, out, json);
    prt_data_free(&d);
    return exit_code(r);
}

int bake_shard_main(const char *scene_arg, const prt_settings *s, const prt_bake_desc *how, const char *spec, const char *previous,
                    const char *out, bool json)
{
    uint32_t index, count;
    if (!bake_shard_parse(spec, &index, &count)) return EXIT_USAGE;
    if (!out) {
        log_error("bake: --shard needs --out PART (a part is not a cache: bake --merge joins the parts into one)");
        return EXIT_USAGE;
    }
    if (previous && s->bounces == 0) {
        log_error("bake: --previous applies to bakes with bounces only (this %s bake is done in one round)",
                  prt_transport_name(s->transport));
        return EXIT_USAGE;
    }
    bn_result r = prt_settings_check(s, "bake");
    if (r) return exit_code(r);
    scene sc;
    if ((r = app_open_scene(scene_arg, &sc))) return exit_code(r);
    prt_part prev = {0};
    if (!(r = prt_mesh_check_budget(&sc, prt_settings_edge_m(s, &sc), s->max_vertices)) && !(r = out_file_not_input(out, scene_arg)))
        r = out_file_check(out, g_cli.force);
    if (!r && previous) r = read_previous(previous, &sc, s, &prev);
    if (r) {
        scene_free(&sc);
        return exit_code(r);
    }
    gpu_context ctx;
    int code;
    if ((r = app_gpu_init(&ctx, false, NULL, 0))) {
        code = exit_code(r);
    } else {
        code = shard_bake(&ctx, &sc, s, how, index, count, &prev, out, json);
        code = app_gpu_finish(&ctx, code);
    }
    prt_part_free(&prev);
    scene_free(&sc);
    return code;
}

bool bake_shard_args_ok(int npos, const char *shard, const char *previous)
{
    if (npos > 1) {
        log_error("bake: one SCENE, %d given (--merge joins part files)", npos);
        return false;
    }
    if (previous && !shard) {
        log_error("bake: --previous applies to --shard only");
        return false;
    }
    return true;
}

int bake_merge_main(const cli_option *opts, const char *const *parts, int n, const char *out, bool json)
{
    for (const cli_option *o = opts; o->name; o++) {
        if (!cli_given(o->target) || !strcmp(o->name, "merge") || !strcmp(o->name, "out") || !strcmp(o->name, "json")) continue;
        log_error("bake: --%s does not apply to --merge (the parts carry the scene and every setting)", o->name);
        return EXIT_USAGE;
    }
    if (!out) {
        log_error("bake: --merge needs --out FILE");
        return EXIT_USAGE;
    }
    for (int i = 0; i < n; i++) {
        bn_result r = out_file_not_input(out, parts[i]);
        if (r) return exit_code(r);
    }
    double t0 = time_now_s();
    prt_merge_result m;
    bn_result r = prt_part_merge(parts, n, out, g_cli.force, &m);
    if (r) return exit_code(r);
    double merge_s = time_now_s() - t0;
    if (json) {
        json_writer j;
        json_begin(&j, stdout, false);
        json_object_begin(&j);
        json_kint(&j, "parts", m.parts);
        json_kint(&j, "bake_vertices", m.vertex_count);
        json_kint(&j, "pass", m.pass);
        json_kint(&j, "rounds", m.bounces + 1);
        json_kstring(&j, "wrote", m.cache ? "cache" : "round");
        json_knumber(&j, "merge_s", merge_s);
        json_knumber(&j, "parts_bake_s", m.parts_bake_s);
        json_kstring(&j, "out", out);
        json_object_end(&j);
        json_end(&j);
    } else if (m.cache) {
        printf("merged      %u parts, %u vertices, in %.3f s (parts baked in %.3f s together): cache %s\n", m.parts, m.vertex_count,
               merge_s, m.parts_bake_s, out);
    } else {
        printf("merged      %u parts of round %d of %d, %u vertices, in %.3f s: round file %s (the next round's --previous)\n",
               m.parts, m.pass, m.bounces, m.vertex_count, merge_s, out);
    }
    return EXIT_OK;
}
