// bounce bake SCENE: precomputes the PRT transport of a scene on the GPU (passes/prt_bake.h) and writes the transport
// cache (src/prt/prt.h; format and location in docs/prt.md) that `render --method prt` and the viewer reuse.
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>

#include "app/app.h"
#include "app/cmd_bake_model.h"
#include "app/cmd_bake_shard.h"
#include "app/commands.h"
#include "core/json.h"
#include "core/util.h"
#include "app/render.h"
#include "passes/prt_bake.h"
#include "prt/prt_adapt.h"

static const char *const transport_choices[] = {"unshadowed", "shadowed", "interreflected", "glossy", NULL};
static const char *const basis_choices[] = {"sh", "haar", NULL};
static const char *const bake_on_choices[] = {"auto", "gpu", "cpu", NULL}; // prt_bake_path order
static const char *const subdiv_choices[] = {"uniform", "adaptive", NULL}; // prt_subdiv order
_Static_assert(PRT_BAKE_AUTO == 0 && PRT_BAKE_GPU == 1 && PRT_BAKE_CPU == 2 && PRT_BAKE_PATH_COUNT == 3, "bake_on_choices");

static const char bake_details[] =
    "Bakes, per vertex of the scene (subdivided first so that transport on vertices can show shadows), the SH transport\n"
    "of the chosen kind with S stratified directions, and stores it with the subdivided mesh in a versioned cache file\n"
    "(header with the scene's content hash and every setting, CRC-32 checksums). Without --out the cache goes to the\n"
    "cache folder ($BOUNCE_CACHE_DIR, else $XDG_CACHE_HOME/bounce, else ~/.cache/bounce; then prt/), where render and\n"
    "view look for it; an up-to-date cache there is kept unless --force. An existing --out FILE is replaced only with\n"
    "--force. A render of a lower order uses the first coefficients of a higher-order cache.\n"
    "With --basis haar the transport is sampled at every texel of a cube of 6 x R x R directions (one ray each), weighted\n"
    "by the texel's solid angle, Haar-transformed per face, thresholded (--threshold: the dropped energy fraction per\n"
    "row) and optionally quantized (--bits), and stored sparse in a Haar cache (.prth; docs/wavelets.md).\n"
    "--shard i/n bakes part i of n of the vertices into a part file; --merge PART... joins a complete set into the cache\n"
    "the one-machine bake writes, byte for byte (with bounces: one round per pass, --previous; docs/scale.md; SH only).\n"
    "Without --order (SH, a diffuse transport, a map): the bake is of order 10 with its noise partner (another seed, a\n"
    "quarter of the rays), the bake `render --method prt` makes for its default, and the model it would render is\n"
    "reported: the selector at the default target 0.02, or at --target-error E, which also picks the rays per vertex\n"
    "(docs/model-selection.md).";

// The summary of a finished bake: text lines, or one JSON object.
// The model line (text) or fields (JSON) of a bake that chose one.
static void print_model(json_writer *j, const prt_data *d, const bake_model *m)
{
    const prt_selection *x = &m->sel;
    char w[48];
    snprintf(w, sizeof w, x->window.kind == SH_WINDOW_NONE ? "%s" : "%s:%.4g", sh_window_name(x->window.kind), x->window.param);
    if (!j) {
        printf("model       %s %g: SH order %d, window %s%s, %u rays%s; predicted error %.4g (truncation %.4g, bake noise %.4g)%s\n",
               m->target_default ? "the default target" : "--target-error", m->target, x->order, w,
               m->sun ? ", the map's compact sources taken out (render's --sun auto)" : "", d->settings.rays,
               m->rays_chosen ? " (chosen)" : "", x->predicted, x->truncation, x->noise, x->met ? "" : ", not predicted to meet it");
        return;
    }
    json_key(j, "model");
    json_object_begin(j);
    json_knumber(j, "target", m->target);
    json_kbool(j, "target_default", m->target_default);
    json_kint(j, "order", x->order);
    json_kstring(j, "window", w);
    json_kbool(j, "sun", m->sun);
    json_kint(j, "sources", m->sources);
    json_kint(j, "rays", d->settings.rays);
    json_kbool(j, "rays_chosen", m->rays_chosen);
    json_knumber(j, "predicted_error", x->predicted);
    json_knumber(j, "predicted_truncation", x->truncation);
    json_knumber(j, "predicted_noise", x->noise);
    json_knumber(j, "predicted_noise_sd", x->noise_sd);
    json_kbool(j, "predicted_meets_target", x->met);
    json_object_end(j);
}

static void print_bake(const scene *sc, const prt_settings *s, const prt_data *d, const prt_bake_stats *st_or_null, const char *path,
                       bool json, const bake_model *m)
{
    const prt_bake_stats none = {0}, *st = st_or_null ? st_or_null : &none;
    struct stat fs;
    long long bytes = stat(path, &fs) == 0 ? (long long)fs.st_size : -1;
    size_t per_vertex = prt_data_bytes_per_vertex(s);
    double rays_s = st->passes_s > 0 ? st->rays / st->passes_s : 0;
    if (json) {
        json_writer j;
        json_begin(&j, stdout, false);
        json_object_begin(&j);
        json_kstring(&j, "scene", sc->name);
        json_kint(&j, "scene_vertices", sc->vertex_count);
        json_kint(&j, "bake_vertices", d->mesh.vertex_count);
        json_kint(&j, "triangles", d->mesh.index_count / 3);
        json_knumber(&j, "max_edge_m", prt_mesh_max_edge(&d->mesh));
        json_kstring(&j, "transport", prt_transport_name(s->transport));
        json_kint(&j, "order", s->order);
        json_kint(&j, "bounces", s->bounces);
        json_kint(&j, "rays", s->rays);
        json_kint(&j, "channels", d->channels);
        json_kstring(&j, "encoding", prt_encoding_name(s->encoding));
        json_knumber(&j, "bake_s", st->total_s);
        json_knumber(&j, "passes_s", st->passes_s);
        json_kint(&j, "rays_traced", (int64_t)st->rays);
        json_knumber(&j, "rays_per_s", rays_s);
        json_kint(&j, "transport_bytes_per_vertex", (int64_t)per_vertex);
        json_kint(&j, "file_bytes", bytes);
        json_kstring(&j, "cache", path);
        json_kstring(&j, "device", d->device);
        json_kstring(&j, "bake_path", prt_bake_path_name(st->path));
        json_kstring(&j, "subdiv", prt_subdiv_name(s->subdiv));
        json_kint(&j, "threads", st->path == PRT_BAKE_CPU ? st->threads : 0);
        json_kbool(&j, "up_to_date", !st_or_null);
        if (m) print_model(&j, d, m);
        json_object_end(&j);
        json_end(&j);
    } else {
        printf("scene       %s: %u vertices, %u triangles\n", sc->name, sc->vertex_count, sc->index_count / 3);
        printf("bake mesh   %u vertices, %u triangles (%u subdivision passes, longest edge %.3g m)\n", d->mesh.vertex_count,
               d->mesh.index_count / 3, d->mesh.passes, prt_mesh_max_edge(&d->mesh));
        printf("transport   %s, order %d (%d coefficients), %d bounces, %u rays per vertex, %u channel%s\n",
               prt_transport_name(s->transport), s->order, s->order * s->order, s->bounces, s->rays, d->channels, d->channels > 1 ? "s" : "");
        if (m) print_model(NULL, d, m);
        if (!st_or_null) return;
        char on[64] = "GPU path";
        if (st->path == PRT_BAKE_CPU) snprintf(on, sizeof on, "CPU path, %u thread%s", st->threads, st->threads == 1 ? "" : "s");
        printf("bake        %.3f s (mesh %.3f, BVH %.3f, pipelines %.3f, passes %.3f); %.3g M rays, %.3g M rays/s; %s\n", st->total_s,
               st->mesh_s, st->bvh_s, st->pipelines_s, st->passes_s, st->rays / 1e6, rays_s / 1e6, on);
        printf("cache       %s: %lld bytes, %zu bytes of transport per vertex (%s)\n", path, bytes, per_vertex,
               prt_encoding_name(s->encoding));
    }
}

// The bake on the device and path `how` names, written to `path` (replacing a file there when forced or when it is
// bounce's own cache folder: a stale or corrupt file there is replaced), and its summary. Returns the exit code.
static int bake_and_write(const scene *sc, const prt_settings *s, const prt_bake_desc *how, const char *path, bool own_folder, bool json)
{
    gpu_context ctx;
    bn_result r = app_gpu_init(&ctx, false, NULL, 0);
    if (r) return exit_code(r);
    prt_data d;
    prt_bake_stats st;
    bool baked = !(r = prt_bake_scene(&ctx, sc, s, how, &d, &st));
    if (baked) r = prt_cache_write(path, &d, g_cli.force || own_folder);
    if (!r) print_bake(sc, s, &d, &st, path, json, NULL);
    if (baked) prt_data_free(&d); // also when the cache could not be written
    return app_gpu_finish(&ctx, exit_code(r));
}

// --target-error and --env apply to a bake that chooses its model (chooses); with --order, --target-error is told
// that --order wins (as render says). False (one error line) when they are given where they do not apply.
static bool model_flags_ok(bool chooses, bool glossy, double target, int order, const char *env_spec, const char *shard)
{
    if (target > 0 && order && !shard && !env_spec && !glossy) {
        log_info("bake: --order %d given: it wins over --target-error %g (no model is chosen)", order, target);
        return true;
    }
    if ((target > 0 || env_spec) && !chooses) {
        log_error("bake: --%s chooses the model of an SH diffuse bake without --order (not with %s)", env_spec ? "env" : "target-error",
                  order ? "--order" : shard ? "--shard" : "--transport glossy");
        return false;
    }
    return true;
}

// Without --order: the model render chooses, under the scene's map (or --env). Returns the exit code, or -1 when the
// scene has no map (then the fixed order 3, as render's default without one). target 0: the default target.
static int bake_choose(const scene *sc, prt_settings *s, const prt_bake_desc *how, const char *scene_arg, const char *out,
                       const char *env_spec, bool json, double target, bool rays_given)
{
    image env;
    char spec[512];
    bn_result r = app_open_env(sc, env_spec, 1024, &env, spec, sizeof spec);
    if (!r && !env.px && target > 0) {
        log_error("bake: --target-error predicts against an environment map, and this scene has none (give --env MAP)");
        r = BN_EINPUT;
    }
    if (!r && out) r = out_file_not_input(out, scene_arg);
    if (!r && out) r = out_file_check(out, g_cli.force);
    int code = r ? exit_code(r) : -1;
    if (!r && env.px)
        code = bake_model_main(sc, &env, s, how, out, g_cli.force, json, target > 0 ? target : RENDER_PRT_DEFAULT_TARGET, !(target > 0),
                               rays_given, print_bake);
    image_free(&env);
    return code;
}

// The fixed-model bake: into --out (never over the input; existing only with --force) or the cache folder (an up-to-date
// entry is kept unless --force). Returns the exit code.
static int bake_to_cache(const scene *sc, const prt_settings *s, const prt_bake_desc *how, const char *input, const char *out, bool json)
{
    char path[1024];
    bn_result r = BN_OK;
    if (out) {
        snprintf(path, sizeof path, "%s", out);
        if (!(r = out_file_not_input(out, input))) r = out_file_check(out, g_cli.force);
    } else if (!prt_cache_default_path(sc, s, path, sizeof path)) {
        log_error("bake: no cache folder (set BOUNCE_CACHE_DIR or HOME), and no --out FILE");
        r = BN_EINPUT;
    } else if (!g_cli.force) {
        prt_data have;
        char why[256];
        if (prt_cache_read(path, sc, s, &have, why, sizeof why) == PRT_CACHE_OK) {
            printf("up to date: %s (%u vertices, order %d; --force rebakes)\n", path, have.mesh.vertex_count, have.settings.order);
            prt_data_free(&have);
            return EXIT_OK;
        }
    }
    if (!r && !out) r = out_file_check(path, true); // the cache folder: bounce's own, a stale file there is replaced
    if (r) return exit_code(r);
    return bake_and_write(sc, s, how, path, !out, json);
}

// --subdiv-error needs --subdiv adaptive, and adaptive needs the whole bake (a shard needs its mesh before the bake).
static bool subdiv_flags_ok(const prt_settings *s, bool error_given, const char *shard)
{
    if (error_given && s->subdiv != PRT_SUBDIV_ADAPTIVE) {
        log_error("bake: --subdiv-error applies to --subdiv adaptive only");
        return false;
    }
    if (shard && s->subdiv == PRT_SUBDIV_ADAPTIVE) {
        log_error("bake: --subdiv adaptive: shards need the mesh before the bake (--shard takes --subdiv uniform)");
        return false;
    }
    return true;
}

int cmd_bake(int argc, char **argv)
{
    static long order, bounces, rays, max_vertices, seed, cube_size, bits, threads;
    static double threshold, target;
    static int transport, basis, bake_on, subdiv;
    static double subdiv_error;
    static bool subdiv_error_set;
    static const char *max_edge, *out, *shard, *previous, *env_spec;
    static bool compact, json, bounces_set, merge;
    static const cli_option opts[] = {
        {"basis", "sh|haar", "the transport's basis (default sh)", OPT_CHOICE, &basis, 0, 0, basis_choices},
        {"order", "L", "SH order: L bands, L^2 coefficients (1..10 diffuse, 1..5 glossy; default: 10 and the model render would "
         "choose, with a map and a diffuse transport; else 3)", OPT_INT, &order, 1, PRT_MAX_ORDER, .scope = "sh"},
        {"transport", "T", "unshadowed, shadowed (default), interreflected or glossy (haar: the first three)", OPT_CHOICE, &transport, 0, 0, transport_choices},
        {"bounces", "B", "interreflection bounces (interreflected: default 2, haar 0..8; glossy: default 0)", OPT_INT, &bounces, 0, PRT_MAX_BOUNCES,
         NULL, &bounces_set},
        {"rays", "S", "stratified directions per vertex (default 1024)", OPT_INT, &rays, 1, PRT_MAX_RAYS, .scope = "sh"},
        {"max-edge", "M|auto", "subdivide to edges of at most M metres (default auto: scene diagonal / 32; 0: none)", OPT_STRING, &max_edge},
        {"max-vertices", "N", "vertex budget of the subdivision (default none; with --max-edge 0: split the longest edges up to N)",
         OPT_INT, &max_vertices, 0, 1 << 28},
        {"seed", "N", "seed of the jitter (default 1)", OPT_INT, &seed, 0, 4294967295.0, .scope = "sh"},
        {"subdiv", "uniform|adaptive", "the bake mesh: uniform to --max-edge (default), or adaptive: a coarse mesh (auto: diagonal / 8) "
         "refined where neighbouring vertices' transport differs (docs/prt.md)", OPT_CHOICE, &subdiv, 0, 0, subdiv_choices, .scope = "sh"},
        {"subdiv-error", "E", "adaptive: split an edge when its ends' occluded transport differs by d with d x its length / the coarse "
         "edge > E (default 0.1)", OPT_FLOAT,
         &subdiv_error, 1e-6, 10, NULL, &subdiv_error_set, .scope = "sh"},
        {"compact", NULL, "store the transport as half floats", OPT_FLAG, &compact, .scope = "sh"},
        {"cube-size", "R", "Haar: texels per cube face side, a power of two 8..128 (default 32)", OPT_INT, &cube_size, 1, 1 << 20,
         .scope = "haar"},
        {"threshold", "E", "Haar: dropped energy fraction per row, in [0, 1) (default 1e-5)", OPT_FLOAT, &threshold, 0, 1, .scope = "haar"},
        {"bits", "0|8|16", "Haar: 0 stores f32 values, 8 or 16 codes with one scale per row (default 0)", OPT_INT, &bits, 0, 16,
         .scope = "haar"},
        {"out", "FILE", "cache file to write (default: the cache folder)", OPT_STRING, &out},
        {"shard", "i/n|auto", "bake part i of n (from 0) of the vertices into the part file --out (auto: from Slurm, Kubernetes or "
                              "GNU parallel; docs/scale.md)", OPT_STRING, &shard, .scope = "sh"},
        {"previous", "ROUND", "with --shard and bounces: the merged previous round (pass b-1) this round's pass gathers from",
         OPT_STRING, &previous, .scope = "sh"},
        {"merge", NULL, "join the part files given instead of SCENE into the cache --out (or the round file of an earlier pass)",
         OPT_FLAG, &merge, .scope = "sh"},
        {"bake-on", "WHERE", "where the bake runs: auto (default: the CPU when the Vulkan device is one), the gpu, or the cpu through "
         "the C twin of the GPU bake (haar: interreflected transport only)", OPT_CHOICE, &bake_on, 0, 0, bake_on_choices, .scope = "sh haar"},
        {"threads", "N", "threads of a CPU bake (default: every core; the result does not depend on it)", OPT_INT, &threads, 1, 256,
         .scope = "sh"},
        {"json", NULL, "print the summary as one JSON object", OPT_FLAG, &json},
        {"target-error", "E", "without --order: choose the model (SH order, window, rays per vertex unless --rays) for a relative "
         "RMS error of at most E, as render --method prt does (default target 0.02, rays 1024)", OPT_FLOAT, &target, 1e-4, 1,
         .scope = "sh"},
        {"env", "MAP", "the map the model is chosen under, as render's --env (default: the scene's own)", OPT_STRING, &env_spec,
         .scope = "sh"},
        {NULL},
    };
    static const cli_command c = {.name = "bake", .usage = "SCENE | --merge PART...",
                                  .summary = "precompute the PRT transport of a scene into a cache",
                                  .details = bake_details, .options = opts, .min_positional = 1, .max_positional = 1 << 16,
                                  .variant = &opts[0]};
    basis = 0, cube_size = PRT_HAAR_DEFAULT_CUBE_SIZE, threshold = PRT_HAAR_DEFAULT_ENERGY_DROP, bits = 0;
    order = PRT_DEFAULT_ORDER, transport = PRT_SHADOWED, bounces = 0, rays = PRT_DEFAULT_RAYS, max_vertices = 0, seed = 1;
    max_edge = out = shard = previous = env_spec = NULL;
    target = 0;
    compact = json = bounces_set = merge = false;
    bake_on = PRT_BAKE_AUTO, threads = 0;
    subdiv = PRT_SUBDIV_UNIFORM, subdiv_error = PRT_ADAPT_DEFAULT_ERROR, subdiv_error_set = false;
    static const char *pos[1 << 16];
    int npos, pr = cli_parse(&c, argc, argv, pos, &npos);
    if (pr) return pr == 1 ? EXIT_OK : EXIT_USAGE;
    if (merge) return bake_merge_main(opts, pos, npos, out, json);
    if (!bake_shard_args_ok(npos, shard, previous)) return EXIT_USAGE;

    if (basis == 1) {
        prt_haar_settings hs;
        prt_haar_settings_default(&hs, (prt_transport)transport);
        if (bounces_set) hs.bounces = (int)bounces;
        hs.cube_size = (uint32_t)cube_size, hs.energy_drop = threshold, hs.bits = (int)bits, hs.max_vertices = (uint32_t)max_vertices;
        if (!prt_parse_edge(max_edge, &hs.max_edge_m)) {
            log_error("bake: --max-edge %s: expected a length in metres (0 = no subdivision) or auto", max_edge);
            return EXIT_USAGE;
        }
        if (cli_given(&bake_on) && hs.transport != PRT_INTERREFLECTED) {
            log_error("bake: --bake-on: the %s Haar bake runs on the GPU only (--bake-on chooses for interreflected transport)",
                      prt_transport_name(hs.transport));
            return EXIT_USAGE;
        }
        return cmd_bake_haar(pos[0], &hs, bake_on, out, json);
    }
    prt_settings s;
    prt_settings_default(&s, (prt_transport)transport);
    s.order = (int)order;
    if (bounces_set) s.bounces = (int)bounces;
    s.rays = (uint32_t)rays, s.max_vertices = (uint32_t)max_vertices, s.seed = (uint64_t)seed;
    s.encoding = compact ? PRT_ENCODING_F16 : PRT_ENCODING_F32;
    s.subdiv = (prt_subdiv)subdiv, s.subdiv_error = (float)subdiv_error;
    if (!prt_parse_edge(max_edge, &s.max_edge_m)) {
        log_error("bake: --max-edge %s: expected a length in metres (0 = no subdivision) or auto", max_edge);
        return EXIT_USAGE;
    }
    if (!subdiv_flags_ok(&s, subdiv_error_set, shard)) return EXIT_USAGE;
    // The input first, then everything that can refuse the bake (the subdivision's budget, the output: an input,
    // existing, or a folder that takes no file), all before the GPU starts and the bake runs.
    prt_bake_desc how = {.path = (prt_bake_path)bake_on, .threads = (uint32_t)threads};
    bool chooses = !cli_given(&order) && s.transport != PRT_GLOSSY && !shard;
    if (!model_flags_ok(chooses, s.transport == PRT_GLOSSY, cli_given(&target) ? target : 0, cli_given(&order) ? (int)order : 0, env_spec, shard)) return EXIT_USAGE;
    if (shard) return bake_shard_main(pos[0], &s, &how, shard, previous, out, json);
    bn_result r = prt_settings_check(&s, "bake");
    if (r) return exit_code(r);
    scene sc;
    if ((r = app_open_scene(pos[0], &sc))) return exit_code(r);
    if ((r = prt_mesh_check_budget(&sc, prt_settings_edge_m(&s, &sc), s.max_vertices))) {
        scene_free(&sc);
        return exit_code(r);
    }
    int code = chooses ? bake_choose(&sc, &s, &how, pos[0], out, env_spec, json, cli_given(&target) ? target : 0, cli_given(&rays)) : -1;
    if (code >= 0) {
        scene_free(&sc);
        return code;
    }
    code = bake_to_cache(&sc, &s, &how, pos[0], out, json);
    scene_free(&sc);
    return code;
}
