// bounce bake SCENE --basis haar: the Haar transport bake (passes/prt_haar_bake.h) into a Haar cache (prt/prt_haar.h;
// docs/wavelets.md). cmd_bake parses the options and calls this.
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>

#include "app/app.h"
#include "app/commands.h"
#include "core/json.h"
#include "core/util.h"
#include "passes/prt_haar_bake.h"

static void summary(const scene *sc, const prt_haar_data *d, const prt_haar_bake_stats *st, const char *path, bool json)
{
    struct stat fs;
    long long bytes = stat(path, &fs) == 0 ? (long long)fs.st_size : -1;
    double per_vertex = prt_haar_bytes_per_vertex(d), rays_s = st->trace_s > 0 ? st->rays / st->trace_s : 0;
    double entries = d->mesh.vertex_count ? (double)d->entry_count / d->mesh.vertex_count : 0;
    const prt_haar_settings *s = &d->settings;
    if (json) {
        json_writer j;
        json_begin(&j, stdout, false);
        json_object_begin(&j);
        json_kstring(&j, "scene", sc->name);
        json_kstring(&j, "basis", "haar");
        json_kint(&j, "bake_vertices", d->mesh.vertex_count);
        json_kint(&j, "triangles", d->mesh.index_count / 3);
        json_kstring(&j, "transport", prt_transport_name(s->transport));
        json_kint(&j, "bounces", s->bounces);
        json_kint(&j, "channels", d->channels);
        json_kint(&j, "cube_size", s->cube_size);
        json_kint(&j, "coefficients", d->coeff_count);
        json_knumber(&j, "threshold", s->energy_drop);
        json_kint(&j, "bits", s->bits);
        json_knumber(&j, "entries_per_vertex", entries);
        json_knumber(&j, "transport_bytes_per_vertex", per_vertex);
        json_knumber(&j, "bake_s", st->total_s);
        json_knumber(&j, "trace_s", st->trace_s);
        json_knumber(&j, "rows_s", st->rows_s);
        if (s->transport == PRT_INTERREFLECTED) json_kstring(&j, "bake_on", prt_bake_path_name(st->path));
        if (s->transport == PRT_INTERREFLECTED) json_knumber(&j, "bounces_s", st->gather_s);
        json_kint(&j, "rays_traced", (int64_t)st->rays);
        json_knumber(&j, "rays_per_s", rays_s);
        json_kint(&j, "file_bytes", bytes);
        json_kstring(&j, "cache", path);
        json_object_end(&j);
        json_end(&j);
        return;
    }
    printf("scene       %s: %u vertices, %u triangles\n", sc->name, sc->vertex_count, sc->index_count / 3);
    printf("bake mesh   %u vertices, %u triangles (%u subdivision passes, longest edge %.3g m)\n", d->mesh.vertex_count,
           d->mesh.index_count / 3, d->mesh.passes, prt_mesh_max_edge(&d->mesh));
    printf("transport   %s, Haar on a cube of 6 x %u x %u (%u coefficients), threshold %g, %s\n", prt_transport_name(s->transport),
           s->cube_size, s->cube_size, d->coeff_count, s->energy_drop, s->bits ? (s->bits == 8 ? "8-bit codes" : "16-bit codes") : "f32");
    if (s->transport == PRT_INTERREFLECTED)
        printf("bounces     %d, %u channel%s, on the %s: %llu gather entries (%.1f per vertex)\n", s->bounces, d->channels,
               d->channels > 1 ? "s" : "", st->path == PRT_BAKE_GPU ? "GPU" : "CPU (2 threads)", (unsigned long long)st->gather_entries,
               d->mesh.vertex_count ? (double)st->gather_entries / d->mesh.vertex_count : 0.0);
    if (s->transport == PRT_INTERREFLECTED)
        printf("bake        %.3f s (mesh %.3f, rays and gather matrix %.3f, bounces %.3f, rows %.3f); %.3g M rays, %.3g M rays/s\n",
               st->total_s, st->mesh_s, st->trace_s, st->gather_s, st->rows_s - st->gather_s, st->rays / 1e6, rays_s / 1e6);
    else
        printf("bake        %.3f s (mesh %.3f, BVH %.3f, pipelines %.3f, rays %.3f, rows %.3f); %.3g M rays, %.3g M rays/s\n", st->total_s,
               st->mesh_s, st->bvh_s, st->pipelines_s, st->trace_s, st->rows_s, st->rays / 1e6, rays_s / 1e6);
    printf("cache       %s: %lld bytes, %.1f entries and %.0f bytes of transport per vertex\n", path, bytes, entries, per_vertex);
}

int cmd_bake_haar(const char *scene_path, const prt_haar_settings *s, int bake_on, const char *out, bool json)
{
    bn_result r = prt_haar_settings_check(s, "bake");
    if (r) return exit_code(r);
    scene sc;
    if ((r = app_open_scene(scene_path, &sc))) return exit_code(r);
    prt_settings edge = {.max_edge_m = s->max_edge_m};
    char path[1024];
    if ((r = prt_mesh_check_budget(&sc, prt_settings_edge_m(&edge, &sc), s->max_vertices))) {
        scene_free(&sc);
        return exit_code(r);
    }
    if (out) {
        snprintf(path, sizeof path, "%s", out);
        if (!(r = out_file_not_input(out, scene_path))) r = out_file_check(out, g_cli.force);
    } else if (!prt_haar_cache_default_path(&sc, s, path, sizeof path)) {
        log_error("bake: no cache folder (set BOUNCE_CACHE_DIR or HOME), and no --out FILE");
        r = BN_EINPUT;
    } else if (!g_cli.force) {
        prt_haar_data have;
        char why[256];
        if (prt_haar_cache_read(path, &sc, s, &have, why, sizeof why) == PRT_CACHE_OK) {
            printf("up to date: %s (%u vertices, Haar R %u; --force rebakes)\n", path, have.mesh.vertex_count, have.settings.cube_size);
            prt_haar_data_free(&have);
            scene_free(&sc);
            return EXIT_OK;
        }
    }
    if (!r && !out) r = out_file_check(path, true); // the cache folder is bounce's own: a stale file there is replaced
    if (r) {
        scene_free(&sc);
        return exit_code(r);
    }
    gpu_context ctx;
    if ((r = app_gpu_init(&ctx, false, NULL, 0))) {
        scene_free(&sc);
        return exit_code(r);
    }
    prt_haar_data d;
    prt_haar_bake_stats st;
    bool baked = !(r = prt_haar_bake_scene(&ctx, &sc, s, &(prt_haar_bake_desc){.path = (prt_bake_path)bake_on}, &d, &st));
    if (baked) r = prt_haar_cache_write(path, &d, g_cli.force || !out);
    if (!r) summary(&sc, &d, &st, path, json);
    if (baked) prt_haar_data_free(&d);
    int code = app_gpu_finish(&ctx, exit_code(r));
    scene_free(&sc);
    return code;
}
