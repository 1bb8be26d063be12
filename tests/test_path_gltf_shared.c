// The path tracer with the glTF material (`--brdf gltf`) on the shared glTF-Sample-Assets PBR samples
// (../shared/data/gltf-pbr; exits 77 when they are absent), on the default device with validation on: the
// EnvironmentTest spheres' directional albedo, the AlphaBlendModeTest cutoffs and the NormalTangentMirrorTest
// tangent handedness, each against the C twins of tests/support/path_gltf_twin.h (the tolerances are derived at
// each test). Split from test_path_gltf.c, whose synthetic scenes need no data.
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/util.h"
#include "gpu_test.h"
#include "image/envmap.h"
#include "passes/path.h"
#include "scene/build.h"
#include "support/path_bed.h"
#include "support/path_gltf_twin.h"

#define Z 5.0

static gpu_context ctx;

static bool load_shared(const char *rel, scene *s)
{
    const char *path = test_shared_or_skip(rel);
    char err[512] = "";
    scene_load_opts o = {.error = err, .error_cap = sizeof err};
    bn_result r = scene_load(path, &o, s);
    CHECK(r == BN_OK, "%s: %s", rel, err);
    return r == BN_OK;
}

// EnvironmentTest: per row (one surface: metallic, white dielectric, black dielectric) 11 spheres of radius 0.647,
// 2 apart, whose metallic and roughness come from a metallicRoughnessTexture. Each sphere is moved to 10x its
// centre, 20 units from the next (a neighbour then covers < 2 degrees, more than 85 degrees from the normal of
// the front point: below 1e-3 of the cosine lobe), and seen alone by an orthographic camera straight at its
// centre, 4x4 pixels over +-0.1 (mu = n.v >= 0.97), under a constant environment of 1 with bounces 0: the pixels'
// mean is then the directional albedo E(mu) of the sphere's material (albedo(), the white-furnace quadrature).
// The expected interval: E over mu in [0.97, 1] and over the roughness and metallic texels of the sphere's front
// cap (the JPEG's texels vary a little within a sphere's island), widened by 5 sigma and 1e-3 (quadrature).
#define ENV_SPHERES 11
static void test_environment_spheres(void)
{
    scene s;
    if (!load_shared("gltf-pbr/EnvironmentTest/glTF/EnvironmentTest.gltf", &s)) return;
    image env;
    BN_CHECK(image_alloc(&env, 64, 32, "white") == BN_OK);
    for (size_t i = 0; i < 64 * 32 * 4; i++) env.px[i] = 1;
    const float radius = 0.647f;
    uint32_t checked = 0;
    for (uint32_t si = 0; si < s.surface_count; si++) {
        const scene_surface *sf = &s.surfaces[si];
        const scene_material *m = &s.materials[sf->material];
        if (m->metallic_roughness_texture < 0) continue;
        float minx = INFINITY;
        for (uint32_t v = sf->first_vertex; v < sf->first_vertex + sf->vertex_count; v++) minx = fminf(minx, s.positions[3 * v]);
        float lo[ENV_SPHERES][3], hi[ENV_SPHERES][3];
        for (int k = 0; k < ENV_SPHERES; k++)
            for (int c = 0; c < 3; c++) lo[k][c] = INFINITY, hi[k][c] = -INFINITY;
        for (uint32_t v = sf->first_vertex; v < sf->first_vertex + sf->vertex_count; v++) {
            int k = (int)floorf((s.positions[3 * v] - minx) / 2);
            k = k < 0 ? 0 : k >= ENV_SPHERES ? ENV_SPHERES - 1 : k;
            for (int c = 0; c < 3; c++) lo[k][c] = fminf(lo[k][c], s.positions[3 * v + c]), hi[k][c] = fmaxf(hi[k][c], s.positions[3 * v + c]);
        }
        // The material per sphere: the range of the texels at the front cap's vertices (z > centre + 0.9 r).
        float rmin[ENV_SPHERES], rmax[ENV_SPHERES], mmin[ENV_SPHERES], mmax[ENV_SPHERES];
        for (int k = 0; k < ENV_SPHERES; k++) rmin[k] = mmin[k] = INFINITY, rmax[k] = mmax[k] = -INFINITY;
        for (uint32_t v = sf->first_vertex; v < sf->first_vertex + sf->vertex_count; v++) {
            int k = (int)floorf((s.positions[3 * v] - minx) / 2);
            k = k < 0 ? 0 : k >= ENV_SPHERES ? ENV_SPHERES - 1 : k;
            float cz = 0.5f * (lo[k][2] + hi[k][2]);
            if (s.positions[3 * v + 2] < cz + 0.9f * radius) continue;
            float uv[2];
            bool edge = false;
            slot_uv_c(m, SCENE_TEX_METALLIC_ROUGHNESS, s.texcoords + 2 * v, s.texcoords + 2 * v, uv);
            bg_v3 mr = texel_at(&s, m->metallic_roughness_texture, uv, false, NULL, &edge);
            rmin[k] = fminf(rmin[k], m->roughness * mr.y), rmax[k] = fmaxf(rmax[k], m->roughness * mr.y);
            mmin[k] = fminf(mmin[k], m->metallic * mr.z), mmax[k] = fmaxf(mmax[k], m->metallic * mr.z);
        }
        // Move the spheres apart (see above).
        for (uint32_t v = sf->first_vertex; v < sf->first_vertex + sf->vertex_count; v++) {
            int k = (int)floorf((s.positions[3 * v] - minx) / 2);
            k = k < 0 ? 0 : k >= ENV_SPHERES ? ENV_SPHERES - 1 : k;
            for (int c = 0; c < 3; c++) s.positions[3 * v + c] += 9 * 0.5f * (lo[k][c] + hi[k][c]);
        }
        scene_update_derived(&s);
        double spread_lo = INFINITY, spread_hi = 0;
        for (int k = 0; k < ENV_SPHERES; k++) {
            if (!(rmax[k] >= rmin[k])) continue;
            vec3 c = v3(10 * 0.5f * (lo[k][0] + hi[k][0]), 10 * 0.5f * (lo[k][1] + hi[k][1]), 10 * 0.5f * (lo[k][2] + hi[k][2]));
            double emin = INFINITY, emax = -INFINITY;
            for (int a = 0; a < 2; a++)
                for (int b = 0; b < 2; b++)
                    for (int mu = 0; mu < 2; mu++) {
                        bg_material bm = {.base = BG_V3(m->base_color[0], m->base_color[1], m->base_color[2]),
                                          .metallic = a ? mmax[k] : mmin[k], .roughness = b ? rmax[k] : rmin[k], .aniso_cos = 1};
                        double e = albedo(bm, mu ? 1.0 : 0.97);
                        emin = fmin(emin, e), emax = fmax(emax, e);
                    }
            render_camera cam;
            memset(&cam, 0, sizeof cam);
            cam.width = cam.height = 4, cam.ortho = true, cam.znear = 0.1f, cam.zfar = 10;
            cam.view = m4_look_at(v3_add(c, v3(0, 0, 3)), c, v3(0, 1, 0));
            cam.proj = m4_ortho(0.1f, 0.1f, 0.1f, 10);
            camera_update(&cam);
            path_settings set = {.bounces = 0, .strategy = PATH_STRATEGY_MIS, .env_scale = 1, .seed = 31 + k, .gltf = true};
            result r;
            if (!path_bed_render(&ctx, &s, &env, &cam, &set, 256, &r)) continue;
            double sum = 0, var = 0;
            for (int i = 0; i < 16; i++) sum += r.mean.px[4 * i + 1], var += r.var[3 * i + 1];
            double mean = sum / 16, sigma = sqrt(var) / 16;
            printf("  %-22s sphere %2d: metallic %.2f-%.2f roughness %.2f-%.2f: %.4f in [%.4f, %.4f] (sigma %.1g)\n", m->name, k,
                   mmin[k], mmax[k], rmin[k], rmax[k], mean, emin, emax, sigma);
            CHECK(mean >= emin - Z * sigma - 1e-3 && mean <= emax + Z * sigma + 1e-3,
                  "%s sphere %d: %.4f outside E's [%.4f, %.4f] (5 sigma %.2g)", m->name, k, mean, emin, emax, Z * sigma);
            spread_lo = fmin(spread_lo, mean), spread_hi = fmax(spread_hi, mean);
            checked++;
            result_free(&r);
        }
        printf("  %s: the spheres' albedos span [%.4f, %.4f]\n", m->name, spread_lo, spread_hi);
    }
    CHECK(checked == 3 * ENV_SPHERES, "EnvironmentTest: %u of %d spheres checked", checked, 3 * ENV_SPHERES);
    image_free(&env);
    scene_free(&s);
}

// AlphaBlendModeTest: the MASK quads (cutoffs 0.25, 0.5 default, 0.75) alone (every other triangle collapsed to
// zero area) before a constant coloured environment, bounces 0, seen straight on by an orthographic camera. Where
// the label texture's alpha is below the cutoff the camera ray passes through and the pixel is the background,
// exactly the map's value with zero variance; where it is above, the quad is there (its shading has variance).
// Pixels whose four bilinear texels are not all on one side of the cutoff are left out.
static void test_alpha_cutoff(void)
{
    scene s;
    if (!load_shared("gltf-pbr/AlphaBlendModeTest/glTF/AlphaBlendModeTest.gltf", &s)) return;
    image env;
    BN_CHECK(image_alloc(&env, 16, 8, "blue") == BN_OK);
    const float bg[3] = {0.2f, 0.5f, 1.0f};
    for (size_t i = 0; i < 16 * 8; i++) env.px[4 * i] = bg[0], env.px[4 * i + 1] = bg[1], env.px[4 * i + 2] = bg[2], env.px[4 * i + 3] = 1;
    static const char *names[] = {"TestCutoff25", "TestCutoffDefault", "TestCutoff75"};
    for (int q = 0; q < 3; q++) {
        int sfi = scene_find_surface(&s, names[q]);
        CHECK(sfi >= 0, "no surface %s", names[q]);
        if (sfi < 0) continue;
        scene c;
        memset(&c, 0, sizeof c);
        // A copy of the indices with every other surface's triangles collapsed onto one vertex (never hit).
        uint32_t *keep = s.indices, *idx = bn_xmalloc(sizeof *idx * s.index_count);
        const scene_surface *sf = &s.surfaces[sfi];
        for (uint32_t i = 0; i < s.index_count; i++)
            idx[i] = i >= sf->first_index && i < sf->first_index + sf->index_count ? s.indices[i] : s.indices[i - i % 3];
        s.indices = idx;
        const scene_material *m = &s.materials[sf->material];
        float lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
        for (uint32_t i = sf->first_index; i < sf->first_index + sf->index_count; i++)
            for (int k = 0; k < 3; k++) lo[k] = fminf(lo[k], s.positions[3 * idx[i] + k]), hi[k] = fmaxf(hi[k], s.positions[3 * idx[i] + k]);
        vec3 ctr = v3(0.5f * (lo[0] + hi[0]), 0.5f * (lo[1] + hi[1]), 0.5f * (lo[2] + hi[2]));
        const uint32_t W = 40, H = 64;
        render_camera cam;
        memset(&cam, 0, sizeof cam);
        cam.width = W, cam.height = H, cam.ortho = true, cam.znear = 0.1f, cam.zfar = 10;
        cam.view = m4_look_at(v3_add(ctr, v3(0, 0, 3)), ctr, v3(0, 1, 0));
        cam.proj = m4_ortho(0.5f * (hi[0] - lo[0]), 0.5f * (hi[0] - lo[0]) * H / W, 0.1f, 10);
        camera_update(&cam);
        path_settings set = {.bounces = 0, .strategy = PATH_STRATEGY_MIS, .env_scale = 1, .seed = 41, .gltf = true};
        result r;
        if (path_bed_render(&ctx, &s, &env, &cam, &set, 16, &r)) {
            uint32_t through = 0, there = 0, bad = 0;
            for (uint32_t y = 0; y < H; y++)
                for (uint32_t x = 0; x < W; x++) {
                    vec3 o, d;
                    camera_pixel_ray(&cam, (float)x, (float)y, &o, &d);
                    vec3 p = v3_madd(o, d, (ctr.z - o.z) / d.z);
                    // The quad's UV at p: its triangles' barycentrics.
                    float uv[2] = {NAN, NAN};
                    for (uint32_t i = sf->first_index; i < sf->first_index + sf->index_count; i += 3) {
                        const uint32_t *ix = idx + i;
                        vec3 A = v3_load(s.positions + 3 * ix[0]), B = v3_load(s.positions + 3 * ix[1]), C = v3_load(s.positions + 3 * ix[2]);
                        vec3 e1 = v3_sub(B, A), e2 = v3_sub(C, A), qv = v3_sub(p, A), n = v3_cross(e1, e2);
                        float dd = v3_dot(n, n), u = v3_dot(v3_cross(qv, e2), n) / dd, v = v3_dot(v3_cross(e1, qv), n) / dd;
                        if (u < 0 || v < 0 || u + v > 1) continue;
                        float t0[2], uvw[2];
                        for (int k = 0; k < 2; k++)
                            t0[k] = (1 - u - v) * s.texcoords[2 * ix[0] + k] + u * s.texcoords[2 * ix[1] + k] + v * s.texcoords[2 * ix[2] + k];
                        slot_uv_c(m, SCENE_TEX_BASE_COLOR, t0, t0, uvw);
                        uv[0] = uvw[0], uv[1] = uvw[1];
                    }
                    if (!isfinite(uv[0])) continue;
                    // The four texels bilinear filtering mixes; alpha = factor x texel alpha (no vertex colours here).
                    const scene_texture *tx = &s.textures[m->base_color_texture];
                    int below = 0, above = 0;
                    for (int k = 0; k < 4; k++) {
                        float tuv[2] = {uv[0] + ((k & 1) ? 0.5f : -0.5f) / tx->width, uv[1] + ((k & 2) ? 0.5f : -0.5f) / tx->height}, a;
                        bool edge = false;
                        texel_at(&s, m->base_color_texture, tuv, true, &a, &edge);
                        a *= m->base_color[3];
                        below += a < m->alpha_cutoff - 0.02f, above += a > m->alpha_cutoff + 0.02f;
                    }
                    size_t i = (size_t)y * W + x;
                    const float *px = r.mean.px + 4 * i;
                    bool is_bg = px[0] == bg[0] && px[1] == bg[1] && px[2] == bg[2] && r.var[3 * i] == 0;
                    if (below == 4) through++, bad += !is_bg;
                    else if (above == 4) there++, bad += is_bg;
                }
            printf("  %-18s cutoff %.2f: %u pixels see through to the environment, %u see the quad\n", names[q], m->alpha_cutoff, through, there);
            CHECK(bad == 0 && through > 50 && there > 50, "%s: %u of %u classified pixels wrong", names[q], bad, through + there);
            result_free(&r);
        }
        s.indices = keep;
        free(idx);
    }
    image_free(&env);
    scene_free(&s);
}

// NormalTangentMirrorTest: per row (5) and group (dielectric, metal) a normal-mapped flat cell with the file's
// UVs ("Normal", tangent handedness +1) and two with mirrored UVs ("V Mirror", "U Mirror", handedness -1), all
// meant to look like the "Geometry" cell. Each flat 0.3 x 0.3 cell (4 vertices; found as the flat connected
// quads of that size) is seen alone-framed by an orthographic camera straight on, 32 x 32 pixels over its middle
// 80 %, lit by a sun from the upper right front, bounces 0, no environment: zero variance, so the cells compare
// pixel by pixel. The RMS difference of each mirrored cell from its row's Normal cell must be below a quarter of
// what the wrong handedness gives (the same renders with the mirrored cells' tangent w forced to +1): the effect
// the test is about, measured in the same run, so the bound holds whatever the texels' own asymmetry is. Only the
// dielectric group (the Normal cell's mean above 0.05) is compared: the metal cells reflect the sun only in a
// highlight a few pixels wide (cell means 2-6e-4), whose pixel-grid aliasing is as large as the effect.
static double cell_rms(const scene *s, const float lo[2], const float hi[2], const image *ref, image *out)
{
    render_camera cam;
    memset(&cam, 0, sizeof cam);
    vec3 c = v3(0.5f * (lo[0] + hi[0]), 0.5f * (lo[1] + hi[1]), 0);
    cam.width = cam.height = 32, cam.ortho = true, cam.znear = 0.1f, cam.zfar = 10;
    cam.view = m4_look_at(v3_add(c, v3(0, 0, 3)), c, v3(0, 1, 0));
    cam.proj = m4_ortho(0.4f * (hi[0] - lo[0]), 0.4f * (hi[1] - lo[1]), 0.1f, 10);
    camera_update(&cam);
    path_settings set = {.bounces = 0, .strategy = PATH_STRATEGY_MIS, .env_scale = 1, .seed = 51, .gltf = true};
    result r;
    if (!path_bed_render(&ctx, s, NULL, &cam, &set, 2, &r)) return INFINITY; // 2: the variance layer needs 2 (both are the same)
    double d2 = 0;
    if (ref)
        for (size_t i = 0; i < 32 * 32 * 4; i++)
            if (i % 4 != 3) d2 += (r.mean.px[i] - ref->px[i]) * (double)(r.mean.px[i] - ref->px[i]);
    if (out) *out = r.mean, r.mean.px = NULL;
    result_free(&r);
    return sqrt(d2 / (32 * 32 * 3));
}

static void test_tangent_mirror(void)
{
    scene s;
    if (!load_shared("gltf-pbr/NormalTangentMirrorTest/glTF/NormalTangentMirrorTest.gltf", &s)) return;
    scene_light sun = scene_light_directional("sun", v3(-0.6f, -0.3f, -0.74f), 3.0f, v3(1, 1, 1));
    s.lights = calloc(1, sizeof *s.lights);
    s.lights[0] = sun;
    s.light_count = 1;
    // The flat 0.3 x 0.3 four-vertex quads: vertices 4k .. 4k+3 of each two-triangle component.
    typedef struct cell { float lo[2], hi[2]; float w; uint32_t first; } cell;
    cell cells[64];
    int n = 0;
    for (uint32_t t = 0; t + 1 < s.index_count / 3 && n < 64; t++) {
        const uint32_t *a = s.indices + 3 * t;
        uint32_t vmin = a[0], vmax = a[0];
        for (int k = 0; k < 6; k++) vmin = a[k] < vmin ? a[k] : vmin, vmax = a[k] > vmax ? a[k] : vmax;
        if (vmax - vmin != 3) continue;
        float lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
        for (uint32_t v = vmin; v <= vmax; v++)
            for (int k = 0; k < 3; k++) lo[k] = fminf(lo[k], s.positions[3 * v + k]), hi[k] = fmaxf(hi[k], s.positions[3 * v + k]);
        if (hi[2] - lo[2] > 1e-3f || fabsf(hi[0] - lo[0] - 0.3f) > 0.02f || fabsf(hi[1] - lo[1] - 0.3f) > 0.02f) continue;
        bool seen = false;
        for (int i = 0; i < n; i++) seen |= cells[i].first == vmin;
        if (seen) continue;
        cells[n++] = (cell){{lo[0], lo[1]}, {hi[0], hi[1]}, s.tangents[4 * vmin + 3], vmin};
    }
    CHECK(n == 30, "NormalTangentMirrorTest: %d flat cells, expected 30 (5 rows x 2 groups x 3)", n);
    double worst_ratio = 0;
    int compared = 0;
    for (int i = 0; i < n; i++) {
        if (cells[i].w < 0) continue; // a "Normal" cell: its row's mirrored ones lie to its right, 0.3 - 0.4 apart
        image ref = {0};
        cell_rms(&s, cells[i].lo, cells[i].hi, NULL, &ref);
        if (!ref.px) continue;
        double mean = 0;
        for (size_t k = 0; k < 32 * 32 * 4; k++) mean += k % 4 != 3 ? ref.px[k] / (32.0 * 32 * 3) : 0;
        if (mean < 0.05) { // the metal group: see above
            image_free(&ref);
            continue;
        }
        for (int j = 0; j < n; j++) {
            if (cells[j].w >= 0 || fabsf(cells[j].lo[1] - cells[i].lo[1]) > 0.05f) continue;
            float dx = cells[j].lo[0] - cells[i].lo[0];
            if (dx < 0.2f || dx > 0.8f) continue;
            double right = cell_rms(&s, cells[j].lo, cells[j].hi, &ref, NULL);
            for (uint32_t v = cells[j].first; v < cells[j].first + 4; v++) s.tangents[4 * v + 3] = 1;
            double wrong = cell_rms(&s, cells[j].lo, cells[j].hi, &ref, NULL);
            for (uint32_t v = cells[j].first; v < cells[j].first + 4; v++) s.tangents[4 * v + 3] = -1;
            printf("  cell at (%.2f, %.2f) vs Normal at (%.2f, %.2f): RMS %.4f, with handedness +1 %.4f (mean %.4f)\n", cells[j].lo[0],
                   cells[j].lo[1], cells[i].lo[0], cells[i].lo[1], right, wrong, mean);
            CHECK(right < 0.25 * wrong, "mirrored cell at (%.2f, %.2f): RMS %.4g not below a quarter of the wrong handedness' %.4g",
                  cells[j].lo[0], cells[j].lo[1], right, wrong);
            worst_ratio = fmax(worst_ratio, right / wrong);
            compared++;
        }
        image_free(&ref);
    }
    printf("  NormalTangentMirrorTest: %d mirrored cells, largest RMS ratio right / wrong handedness %.3f\n", compared, worst_ratio);
    CHECK(compared == 10, "NormalTangentMirrorTest: %d mirrored cells compared, expected 10", compared);
    scene_free(&s);
}

int main(void)
{
    test_shared_or_skip("gltf-pbr"); // exits 77 when the samples are absent
    gpu_test_init(&ctx, false);
    double t0 = time_now_s();
    test_tangent_mirror();
    printf("[NormalTangentMirrorTest: %.1f s]\n", time_now_s() - t0);
    t0 = time_now_s();
    test_alpha_cutoff();
    printf("[AlphaBlendModeTest: %.1f s]\n", time_now_s() - t0);
    t0 = time_now_s();
    test_environment_spheres();
    printf("[EnvironmentTest: %.1f s]\n", time_now_s() - t0);
    gpu_test_finish(&ctx);
    return check_report();
}
