// EnvironmentTest's spheres as the glTF test beds measure them (test_raster_gltf_shared.c's set-up, shared here for
// test_prt_gltf_shared.c): each sphere of a row (3 rows of 11: metal, white and black dielectric, roughness 0..1 from
// a metallicRoughnessTexture) is moved to 10x its centre so no neighbour shows in its reflections, and seen alone by
// an orthographic camera at its centre, GLTF_SPHERES_R x GLTF_SPHERES_R pixels over +-1.05 radius; the per-sphere
// table against the path tracer (gltf_spheres_table) with the disc metric (gltf_spheres_disc_error). Header-only.
#pragma once
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "passes/camera.h"
#include "support/path_bed.h"
#include "support/path_gltf_twin.h"

#define GLTF_SPHERES 11
#define GLTF_SPHERES_R 24
#define GLTF_SPHERES_RADIUS 0.647f

typedef struct gltf_sphere {
    vec3 centre;          // after the move
    float metallic, roughness; // the mean of the texels at the front cap's vertices
    bool found;
} gltf_sphere;

// Per sphere of a row's surface: bounds, the material at the front cap, then the move (test_path_gltf_shared.c).
static inline void gltf_spheres_spread_row(scene *s, const scene_surface *sf, gltf_sphere out[GLTF_SPHERES])
{
    const scene_material *m = &s->materials[sf->material];
    float minx = INFINITY, lo[GLTF_SPHERES][3], hi[GLTF_SPHERES][3], msum[GLTF_SPHERES] = {0}, rsum[GLTF_SPHERES] = {0};
    int cnt[GLTF_SPHERES] = {0};
    for (uint32_t v = sf->first_vertex; v < sf->first_vertex + sf->vertex_count; v++) minx = fminf(minx, s->positions[3 * v]);
    for (int k = 0; k < GLTF_SPHERES; k++)
        for (int c = 0; c < 3; c++) lo[k][c] = INFINITY, hi[k][c] = -INFINITY;
    int *which = malloc(sizeof(int) * sf->vertex_count);
    for (uint32_t v = sf->first_vertex; v < sf->first_vertex + sf->vertex_count; v++) {
        int k = (int)floorf((s->positions[3 * v] - minx) / 2);
        k = k < 0 ? 0 : k >= GLTF_SPHERES ? GLTF_SPHERES - 1 : k;
        which[v - sf->first_vertex] = k;
        for (int c = 0; c < 3; c++) lo[k][c] = fminf(lo[k][c], s->positions[3 * v + c]), hi[k][c] = fmaxf(hi[k][c], s->positions[3 * v + c]);
    }
    for (uint32_t v = sf->first_vertex; v < sf->first_vertex + sf->vertex_count; v++) {
        int k = which[v - sf->first_vertex];
        if (s->positions[3 * v + 2] < 0.5f * (lo[k][2] + hi[k][2]) + 0.9f * GLTF_SPHERES_RADIUS) continue;
        float uv[2];
        bool edge = false;
        slot_uv_c(m, SCENE_TEX_METALLIC_ROUGHNESS, s->texcoords + 2 * v, s->texcoords + 2 * v, uv);
        bg_v3 mr = texel_at(s, m->metallic_roughness_texture, uv, false, NULL, &edge);
        msum[k] += m->metallic * mr.z, rsum[k] += m->roughness * mr.y, cnt[k]++;
    }
    for (uint32_t v = sf->first_vertex; v < sf->first_vertex + sf->vertex_count; v++) {
        int k = which[v - sf->first_vertex];
        for (int c = 0; c < 3; c++) s->positions[3 * v + c] += 9 * 0.5f * (lo[k][c] + hi[k][c]);
    }
    free(which);
    for (int k = 0; k < GLTF_SPHERES; k++) {
        out[k].found = cnt[k] > 0;
        out[k].centre = v3(10 * 0.5f * (lo[k][0] + hi[k][0]), 10 * 0.5f * (lo[k][1] + hi[k][1]), 10 * 0.5f * (lo[k][2] + hi[k][2]));
        out[k].metallic = cnt[k] ? msum[k] / cnt[k] : 0, out[k].roughness = cnt[k] ? rsum[k] / cnt[k] : 0;
    }
}

static inline render_camera gltf_spheres_camera(vec3 c)
{
    render_camera cam;
    memset(&cam, 0, sizeof cam);
    cam.width = cam.height = GLTF_SPHERES_R, cam.ortho = true, cam.znear = 0.1f, cam.zfar = 10;
    cam.view = m4_look_at(v3_add(c, v3(0, 0, 3)), c, v3(0, 1, 0));
    cam.proj = m4_ortho(1.05f * GLTF_SPHERES_RADIUS, 1.05f * GLTF_SPHERES_RADIUS, 0.1f, 10);
    camera_update(&cam);
    return cam;
}


static inline double gltf_spheres_lum(const float *p) { return 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2]; }

// The beds' metric on one sphere's disc (the pixels whose centre lies within 0.9 radius of the sphere's centre,
// n.v >= 0.44) of an R x R image `img` against the path-traced reference p: per pixel |img - path| / path of the
// luminance, averaged (the mean relative error, MRE); the mean signed relative error; and the path tracer's own noise,
// the mean of sigma / mean (part of every MRE: per pixel |a + e| <= |a| + |e| and E|e| <= sigma). The map has negative
// texels: a dark pixel's mean can come out <= 0, where a relative error means nothing; such pixels are left out and
// counted in *dropped.
static inline void gltf_spheres_disc_error(const float *img, const result *p, double *mre, double *bias, double *noise, int *dropped)
{
    const int R = GLTF_SPHERES_R;
    int n = 0;
    *mre = *bias = *noise = 0, *dropped = 0;
    for (int y = 0; y < R; y++)
        for (int x = 0; x < R; x++) {
            double dx = ((x + 0.5) / R * 2 - 1) * 1.05, dy = ((y + 0.5) / R * 2 - 1) * 1.05;
            if (dx * dx + dy * dy > 0.81) continue;
            size_t i = (size_t)y * R + x;
            double ref = gltf_spheres_lum(p->mean.px + 4 * i);
            double sig = sqrt(0.2126 * 0.2126 * p->var[3 * i] + 0.7152 * 0.7152 * p->var[3 * i + 1] + 0.0722 * 0.0722 * p->var[3 * i + 2]);
            if (!(ref > 0)) {
                (*dropped)++;
                continue;
            }
            double v = gltf_spheres_lum(img + 4 * i);
            *mre += fabs(v - ref) / ref, *bias += (v - ref) / ref, *noise += sig / ref, n++;
        }
    *mre /= n, *bias /= n, *noise /= n;
}

// The rows of EnvironmentTest's spheres: each surface with a metallicRoughnessTexture (3 of them) spread by
// gltf_spheres_spread_row, its material's name in row_name[]; then the scene's derived data. Returns the row count.
static inline int gltf_spheres_rows(scene *s, gltf_sphere sph[3][GLTF_SPHERES], const char *row_name[3])
{
    int rows = 0;
    for (uint32_t si = 0; si < s->surface_count && rows < 3; si++) {
        const scene_surface *sf = &s->surfaces[si];
        if (s->materials[sf->material].metallic_roughness_texture < 0) continue;
        row_name[rows] = s->materials[sf->material].name;
        gltf_spheres_spread_row(s, sf, sph[rows++]);
    }
    scene_update_derived(s);
    return rows;
}

// One method's image of a sphere under cam (R x R RGBA floats into out; false when it failed), and what a test checks
// of a sphere's numbers (gltf_spheres_disc_error's).
typedef bool (*gltf_spheres_image_fn)(void *arg, const render_camera *cam, float *out);
typedef void (*gltf_spheres_check_fn)(void *arg, int row, const char *row_name, int k, const gltf_sphere *q, double mre, double noise);

// The per-sphere table of the glTF test beds: for every sphere found, the path-traced reference (bounces 0, MIS,
// --brdf gltf, spp samples, seed 7 + k + 11 row) and the method's image under the sphere's camera, their disc error
// printed (MRE, signed error, path noise) and handed to check. Returns false when the image buffer cannot be made.
static inline bool gltf_spheres_table(gpu_context *ctx, const scene *s, const image *env, gltf_sphere sph[3][GLTF_SPHERES], int rows,
                                      const char *const row_name[3], uint32_t spp, gltf_spheres_image_fn image_of,
                                      gltf_spheres_check_fn check, void *arg)
{
    float *img = malloc(sizeof(float) * 4 * GLTF_SPHERES_R * GLTF_SPHERES_R);
    if (!img) return false;
    for (int row = 0; row < rows; row++) {
        static const char *const kind[3] = {"metal", "white dielectric", "black dielectric"};
        printf("  %s (%s):\n   ", kind[row], row_name[row]);
        for (int k = 0; k < GLTF_SPHERES; k++) {
            const gltf_sphere *q = &sph[row][k];
            if (!q->found) continue;
            render_camera cam = gltf_spheres_camera(q->centre);
            path_settings ps = {.bounces = 0, .strategy = PATH_STRATEGY_MIS, .env_scale = 1, .seed = 7 + k + 11 * row, .gltf = true};
            result p;
            if (!path_bed_render(ctx, s, env, &cam, &ps, spp, &p)) continue;
            if (image_of(arg, &cam, img)) {
                double mre, bias, noise;
                int dropped;
                gltf_spheres_disc_error(img, &p, &mre, &bias, &noise, &dropped);
                if (dropped) printf(" [%d px <= 0 left out]", dropped);
                printf(" r%.2f %5.1f%% (%+.1f%%, %.1f%%)", q->roughness, 100 * mre, 100 * bias, 100 * noise);
                check(arg, row, row_name[row], k, q, mre, noise);
            }
            result_free(&p);
        }
        printf("   [metallic %.2f]\n", sph[row][0].metallic);
    }
    free(img);
    return true;
}
