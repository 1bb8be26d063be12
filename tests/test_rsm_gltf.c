// Glossy receivers in the RSM gather (issue 13, "rsm (glossy receivers; reflectors stay diffuse as the paper assumes:
// document and measure what that costs)"; docs/rsm.md "Glossy receivers"). The scene: the built-in Cornell box with
// glTF materials: the white surfaces (floor, ceiling, back wall, boxes) a dielectric of roughness 0.3, the red wall a
// metal of roughness 0.45, the green wall rough (1) dielectric; its spot light. Checks:
//   - the GPU gather with every texel (and with the sampled pattern) against its C twin rsm_gather_gltf_cpu on the
//     read-back RSM and G-buffer, pixel by pixel;
//   - the Lambertian gather of the same scene is unchanged by the glossy code (rsm_gather_cpu);
//   - against the path tracer's one bounce with the same BRDF (T = (--bounces 1) - (--bounces 0), --brdf gltf), per
//     region: the glossy gather's ratio to T, next to the Lambertian gather's (what glossy receivers buy), printed for
//     docs/rsm.md; asserted: on the glossy floor the glTF receivers are closer to T than Lambert ones.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/util.h"
#include "gpu_test.h"
#include "image/image.h"
#include "passes/path.h"
#include "scene/build.h"
#include "support/rsm_eval.h"

#define W 64u
#define H 36u
#define NPX ((size_t)W * H)
#define S_MAP 64u
#define FLT_EPS 5.96e-8 // 2^-24, float's unit roundoff

static gpu_context ctx;

// The built-in box, its materials made glossy (see the top of the file), through a glTF file and back (the file stays
// in the test's scratch folder: docs/rsm.md's command-line measurements render it).
static bool glossy_box(scene *out)
{
    scene s;
    if (scene_builtin("cornell", &s) != BN_OK) return false;
    for (uint32_t i = 0; i < s.material_count; i++) {
        scene_material *m = &s.materials[i];
        if (!strcmp(m->name, "white")) m->metallic = 0, m->roughness = 0.3f;
        else if (!strcmp(m->name, "red")) m->metallic = 1, m->roughness = 0.45f;
    }
    const char *path = BOUNCE_TEST_TMP "/rsm_gltf_box.gltf";
    bool ok = scene_write_gltf(&s, path, true) == BN_OK;
    scene_free(&s);
    CHECK(ok, "write %s", path);
    ok = ok && scene_load(path, &(scene_load_opts){0}, out) == BN_OK;
    CHECK(ok, "load %s", path);
    if (!ok) return false;
    int glossy = 0;
    for (uint32_t i = 0; i < out->material_count; i++) {
        const scene_material *m = &out->materials[i];
        glossy += (!strcmp(m->name, "white") && m->metallic == 0 && fabsf(m->roughness - 0.3f) < 1e-6f) ||
                  (!strcmp(m->name, "red") && m->metallic == 1 && fabsf(m->roughness - 0.45f) < 1e-6f);
    }
    CHECK(glossy == 2 && out->light_count == 1, "the materials and the spot survive the glTF round trip");
    return glossy == 2;
}

static rsm_settings every_texel(bool gltf)
{
    return (rsm_settings){.width = W, .height = H, .rsm_size = S_MAP, .samples = 0, .r_max = 1.0f, .indirect_scale = 1,
                          .lowres = 1, .store_indirect = true, .pattern = RSM_PATTERN_FIXED, .filter = RSM_FILTER_NONE,
                          .direct = {.shadow_size = 256, .pcf_radius = 1, .gltf = gltf}};
}

// A half-float G-buffer target read back as floats (4 per pixel).
static bool read_half(gpu_image *img, float *out)
{
    uint16_t *h = malloc(NPX * 4 * sizeof *h);
    bool ok = h && gpu_image_readback(&ctx, img, 0, h, NPX * 4 * sizeof *h) == BN_OK;
    for (size_t k = 0; ok && k < NPX * 4; k++) out[k] = image_half_to_float(h[k]);
    free(h);
    return ok;
}

// The GPU gather against its C twin, pixel by pixel: indirect = K m / pi E' (glossy) or K rho / pi E (Lambert). Every
// texel: the shader sums S^2 positive terms in float, relative error at most n u with n = S^2 (Higham's bound for
// recursive summation: 2.4e-4), plus the BRDF's own float evaluation per term (bg_eval: about 40 operations on
// unit vectors, each term's relative error a few tens of u, which a sum of positive terms does not amplify): 64 u.
// Sampled: n = N, and up to 1 % of the values may differ where the pattern's rotation rounds a sample onto the
// neighbouring texel (test_rsm.c's mirror allows the same).
static void check_mirror(const rsm_frame *f, const rsm_layer_cpu *map, const rsm_settings *rs, const rsm_renderer *r,
                         const render_camera *cam, const float *emissive, const float *aniso)
{
    float(*table)[4] = malloc(RSM_MAX_SAMPLES * sizeof *table);
    rsm_sample_table(rs->samples, table);
    uint32_t flags = (rs->samples ? 0 : RSM_FLAG_EXHAUSTIVE) | (rs->pattern == RSM_PATTERN_INTERLEAVED ? RSM_FLAG_INTERLEAVE : 0);
    // F > 1 (no filter): only the list pass's pixels (exact, w = 1, and not a low-resolution sample's own pixel) are
    // gathered per pixel; they are compared with the list pass's twin (a glossy receiver's mean over 2 x 2 cells).
    uint32_t F = rs->lowres;
    double norm = rs->samples ? r->norm_normalized : 1;
    double bound = ((rs->samples ? rs->samples : S_MAP * S_MAP) + 64.0) * FLT_EPS;
    int compared = 0, off = 0;
    double worst = 0;
    for (uint32_t y = 0; y < H; y++)
        for (uint32_t x = 0; x < W; x++) {
            size_t i = (size_t)y * W + x;
            const float *al = f->albedo + 4 * i, *p = f->position + 4 * i, *nn = f->normal + 4 * i;
            if (p[3] == 0 || al[3] == 0) continue;
            bool sample_px = (x % F == F / 2 || x == W - 1) && (y % F == F / 2 || y == H - 1);
            if (F > 1 && (f->indirect[4 * i + 3] != 1.0f || sample_px)) continue;
            vec3 xp = v3(p[0], p[1], p[2]);
            rsm_receiver_cpu rc = {.base = v3(al[0], al[1], al[2]), .metallic = emissive[4 * i + 3], .roughness = nn[3],
                                   .aniso = {aniso[4 * i], aniso[4 * i + 1], aniso[4 * i + 2], aniso[4 * i + 3]},
                                   .view = rsm_view_dir(cam, xp)};
            double E[3];
            (F > 1 ? rsm_gather_gltf_list_cpu : rsm_gather_gltf_cpu)(map, 1, (const float(*)[4])table, rs->samples, rs->r_max, norm, flags, rs->rotation_turns, x, y, xp,
                                v3_norm(v3(nn[0], nn[1], nn[2])), rs->direct.gltf ? &rc : NULL, NULL, E);
            for (int c = 0; c < 3; c++) {
                double m = rs->direct.gltf ? fmax(al[c], RSM_GLTF_MIN_BASE) : al[c];
                if (m < 0.05 || !(E[c] > 1e-6)) continue;
                double rel = fabs(f->indirect[4 * i + c] / (m / M_PI) - E[c]) / E[c];
                compared++;
                if (rel > bound) off++;
                else worst = fmax(worst, rel);
            }
        }
    printf("mirror, %s receivers, %s, F %u: %d values, %d beyond %.1e, worst inlier %.2e\n", rs->direct.gltf ? "gltf" : "lambert",
           rs->samples ? "sampled" : "every texel", F, compared, off, bound, worst);
    CHECK(compared > (F > 1 ? 60 : 1000), "%d values", compared); // F > 1: the list (edges) of a 16 x 9 grid
    CHECK(off <= (rs->samples ? compared / 100 : 0), "%d of %d values beyond %.1e", off, compared, bound);
    free(table);
}

// One frame with settings rs, checked against the twin; the frame stays in *f.
static bool render_checked(rsm_testbed *t, rsm_settings rs, rsm_frame *f)
{
    rsm_renderer r;
    if (rsm_create(&ctx, &t->gs, &rs, &r) != BN_OK) {
        CHECK(false, "rsm_create");
        return false;
    }
    rsm_layer_cpu map;
    float *em = malloc(NPX * 4 * sizeof *em), *an = malloc(NPX * 4 * sizeof *an);
    bool ok = r.light_count == 1 && rsm_frame_render(&ctx, &r, &t->gs, &t->env, &t->cam, f) == BN_OK;
    CHECK(ok, "frame (%u layers)", r.light_count);
    ok = ok && rsm_layer_read(&ctx, &r, 0, &map) == BN_OK && read_half(&r.direct.gb.emissive, em) && read_half(&r.direct.gb.aniso, an);
    if (ok) {
        CHECK(rsm_frame_nonfinite(f) == 0);
        check_mirror(f, &map, &rs, &r, &t->cam, em, an);
        rsm_layer_free(&map);
    }
    free(em), free(an);
    rsm_destroy(&ctx, &r);
    return ok;
}

// One path-traced image (radiance, 3 per pixel) and its variance (s^2 / n per pixel and channel), with the glTF BRDF.
static bool path_image(rsm_testbed *t, int bounces, uint32_t spp, double *L, double *var)
{
    path_settings set = {.bounces = bounces, .seed = 11, .mode = PATH_MODE_FULL, .strategy = PATH_STRATEGY_MIS, .env_scale = 1.0f,
                         .gltf = true};
    path_tracer pt;
    if (path_tracer_create(&ctx, t->s, NULL, &t->cam, &set, &pt) != BN_OK) {
        CHECK(false, "path_tracer_create");
        return false;
    }
    image mean = {0};
    float *v = NULL;
    bool ok = path_tracer_add_samples(&ctx, &pt, spp) == BN_OK && path_tracer_read(&ctx, &pt, &mean, &v) == BN_OK;
    path_tracer_destroy(&ctx, &pt);
    CHECK(ok, "path tracing (bounces %d)", bounces);
    for (size_t i = 0; ok && i < NPX; i++)
        for (int c = 0; c < 3; c++) L[3 * i + c] = mean.px[4 * i + c], var[3 * i + c] = v[3 * i + c];
    image_free(&mean);
    free(v);
    return ok;
}

// The region of each pixel whose ray-cast receiver is the surface the G-buffer sees (test_rsm_point.c's rule), 0xff
// elsewhere; surf: that receiver's scene surface (-1 elsewhere).
static void pixel_regions(rsm_testbed *t, const rsm_frame *f, uint8_t *reg, int32_t *surf)
{
    memset(reg, 0xff, NPX);
    for (size_t i = 0; i < NPX; i++) surf[i] = -1;
    rsm_receivers rcv;
    if (rsm_receivers_from_camera(t->s, &t->bvh, &t->cam, &rcv) != BN_OK) {
        CHECK(false, "receivers");
        return;
    }
    for (size_t i = 0; i < NPX; i++) {
        if (rcv.surface[i] < 0) continue;
        int r = rsm_region_of_surface(t->s, rcv.surface[i]);
        const float *p = f->position + 4 * i, *n = f->normal + 4 * i;
        const double *q = rcv.position + 3 * i, *rn = rcv.normal + 3 * i;
        double d2 = 0, c2 = 0, dot = 0, nn = 0;
        for (int k = 0; k < 3; k++)
            d2 += (p[k] - q[k]) * (p[k] - q[k]), c2 += (q[k] - rcv.camera[k]) * (q[k] - rcv.camera[k]), dot += n[k] * rn[k],
                nn += n[k] * n[k];
        if (r <= RSM_REGION_BOXES && p[3] != 0 && f->albedo[4 * i + 3] != 0 && d2 <= 1e-6 * c2 && dot >= 0.9 * sqrt(nn))
            reg[i] = (uint8_t)r, surf[i] = rcv.surface[i];
    }
    rsm_receivers_free(&rcv);
}

// The path-traced images: one bounce (B1), direct (B0), one bounce with the white surfaces fully rough (A1), each with
// its variance (s^2 / n per pixel and channel); the CPU reference with glossy receivers without (R0) and with (R1) the
// indirect segment's visibility, 3 per pixel, at the grid pixels (grid[i]).
typedef struct refs {
    double *B1, *v1, *B0, *v0, *A1, *vA, *R0, *R1;
    uint8_t *grid;
} refs;
#define REF_STRIDE 3u

// R0 and R1 at one pixel of every REF_STRIDE^2 cell whose receiver is the surface the G-buffer sees (reg), receivers
// as rsm_receivers_from_camera casts them, their material the surface's factors (the scene has no textures).
static bool reference_images(rsm_testbed *t, const uint8_t *reg, refs *r)
{
    rsm_reference ref;
    if (rsm_reference_init(&ref, &(rsm_reference_desc){.scene = t->s, .bvh = &t->bvh, .cell_m = 0.06, .threads = 1}) != BN_OK) {
        CHECK(false, "reference");
        return false;
    }
    rsm_receivers rcv;
    if (rsm_receivers_from_camera(t->s, &t->bvh, &t->cam, &rcv) != BN_OK) {
        rsm_reference_finish(&ref);
        CHECK(false, "receivers");
        return false;
    }
    for (uint32_t y = REF_STRIDE / 2; y < H; y += REF_STRIDE)
        for (uint32_t x = REF_STRIDE / 2; x < W; x += REF_STRIDE) {
            size_t i = (size_t)y * W + x;
            if (reg[i] == 0xff || rcv.surface[i] < 0) continue;
            const scene_material *m = &t->s->materials[t->s->surfaces[rcv.surface[i]].material];
            const double *px = rcv.position + 3 * i, *pn = rcv.normal + 3 * i;
            rsm_reference_gltf g = {.base = {m->base_color[0], m->base_color[1], m->base_color[2]}, .metallic = m->metallic,
                                    .roughness = m->roughness};
            double vl = 0;
            for (int c = 0; c < 3; c++) g.view[c] = rcv.camera[c] - px[c], vl += g.view[c] * g.view[c];
            for (int c = 0; c < 3; c++) g.view[c] /= sqrt(vl);
            ref.desc.visibility = false;
            rsm_reference_radiance_gltf(&ref, px, pn, &g, r->R0 + 3 * i);
            ref.desc.visibility = true;
            rsm_reference_radiance_gltf(&ref, px, pn, &g, r->R1 + 3 * i);
            r->grid[i] = 1;
        }
    rsm_receivers_free(&rcv);
    rsm_reference_finish(&ref);
    return true;
}

// Sums over the pixels of one row of the table: region r (0..3) or, r < 0, the surfaces of material `name`; the reference
// sums (and the RSM's and T's on the same pixels) over the grid pixels.
typedef struct sums {
    double g, l, t, tv, eg, el, ta, tav;       // every pixel of the row
    double gg, lg, tg, r0, r1, e0g, e0l;       // its grid pixels: RSM gltf, RSM lambert, T, R0, R1, |RSM - R0| (gltf, lambert)
    uint32_t px, grid;
} sums;

static sums region_sums(const rsm_testbed *t, const uint8_t *reg, const int32_t *surf, int r, const char *name, const rsm_frame *g,
                        const rsm_frame *l, const refs *p)
{
    sums z = {0};
    for (size_t i = 0; i < NPX; i++) {
        if (reg[i] == 0xff || (r >= 0 ? reg[i] != r : strcmp(t->s->materials[t->s->surfaces[surf[i]].material].name, name) != 0))
            continue;
        z.px++;
        z.grid += p->grid[i];
        for (int c = 0; c < 3; c++) {
            size_t k = 3 * i + c;
            double T = p->B1[k] - p->B0[k], G = g->indirect[4 * i + c], L = l->indirect[4 * i + c];
            z.g += G, z.l += L, z.t += T, z.tv += p->v1[k] + p->v0[k], z.eg += fabs(G - T), z.el += fabs(L - T);
            z.ta += p->A1[k] - p->B0[k], z.tav += p->vA[k] + p->v0[k];
            if (!p->grid[i]) continue;
            z.gg += G, z.lg += L, z.tg += T, z.r0 += p->R0[k], z.r1 += p->R1[k];
            z.e0g += fabs(G - p->R0[k]), z.e0l += fabs(L - p->R0[k]);
        }
    }
    return z;
}

// Every-texel RSM with glTF receivers (g) and with Lambert receivers (l) against the CPU one-bounce reference with glossy
// receivers and Lambertian reflectors, without visibility (R0: what RSM estimates) and with it (R1), and against the path
// tracer's one bounce T with the glTF BRDF everywhere (reflectors glossy too), per region and on the two coloured walls.
// The decomposition printed for docs/rsm.md: RSM / R0 the discretisation, R1 / R0 the visibility RSM ignores, T / R1 what
// the diffuse reflectors cost (T's reflectors are glossy, R1's Lambertian, both see the same visibility). A second
// measure of the last: T_A, the one bounce with the white surfaces (floor, ceiling, back wall, boxes: the reflectors of
// most of the light) fully rough; RSM's texels are the same in both scenes (base colour only), so on the coloured walls,
// whose materials do not change, T / T_A - 1 is the error of ignoring the white reflectors' gloss.
static void test_against_references(rsm_testbed *t, scene *s, const rsm_frame *g, const rsm_frame *l)
{
    uint8_t *reg = malloc(NPX);
    int32_t *surf = malloc(NPX * sizeof *surf);
    refs p = {.grid = calloc(NPX, 1)};
    double **all[8] = {&p.B1, &p.v1, &p.B0, &p.v0, &p.A1, &p.vA, &p.R0, &p.R1};
    for (int k = 0; k < 8; k++) *all[k] = calloc(3 * NPX, sizeof(double));
    pixel_regions(t, g, reg, surf);
    bool ok = reference_images(t, reg, &p) && path_image(t, 1, 512, p.B1, p.v1) && path_image(t, 0, 4, p.B0, p.v0);
    int white = -1;
    for (uint32_t i = 0; i < s->material_count; i++)
        if (!strcmp(s->materials[i].name, "white")) white = (int)i;
    CHECK(white >= 0, "the white material");
    if (ok && white >= 0) {
        s->materials[white].roughness = 1;
        ok = path_image(t, 1, 512, p.A1, p.vA);
        s->materials[white].roughness = 0.3f;
    }
    CHECK(ok, "references");
    static const char *const walls[2] = {"red", "green"}; // the left and the right wall's materials
    for (int r = 0; ok && r < 6; r++) {
        const char *name = r < 4 ? rsm_region_names[r] : walls[r - 4];
        sums z = region_sums(t, reg, surf, r < 4 ? r : -1, name, g, l, &p);
        double sT = sqrt(z.tv) / z.t, sA = sqrt(z.tav) / z.ta;
        printf("%-8s %4u px (%3u grid): RSM gltf / R0 %.4f (L1 %.3f), RSM lambert / R0 %.4f (L1 %.3f), R1 / R0 %.4f, T / R1 %.4f; "
               "all pixels: RSM gltf / T %.4f, RSM lambert / T %.4f (sigma(T) %.4f), T / T(white rough) %.4f (sigma %.4f)\n",
               name, z.px, z.grid, z.gg / z.r0, z.e0g / z.r0, z.lg / z.r0, z.e0l / z.r0, z.r1 / z.r0, z.tg / z.r1, z.g / z.t,
               z.l / z.t, sT, z.t / z.ta, sqrt(sT * sT + sA * sA));
        CHECK(z.px > 30 && z.grid > 3, "%s: %u pixels, %u on the grid", name, z.px, z.grid);
        // The quantity: the glTF gather is closer to the glossy reference than the Lambertian gather, pixel by pixel.
        CHECK(z.e0g < z.e0l, "%s: L1 against R0 %.3f with glTF receivers, %.3f with Lambert ones", name, z.e0g / z.r0, z.e0l / z.r0);
    }
    for (int k = 0; k < 8; k++) free(*all[k]);
    free(reg), free(surf), free(p.grid);
}

int main(void)
{
    gpu_test_init(&ctx, false);
    scene s;
    if (!glossy_box(&s)) {
        gpu_test_finish(&ctx);
        return check_report();
    }
    rsm_testbed t;
    // The CPU reference of the test bed (Lambertian, 6 cm cells, one pixel of every 4 x 4 cell) is not what this test
    // compares with; the bed provides the scene's GPU side, the BVH and the camera.
    if (rsm_testbed_init(&t, &ctx, &s, W, H, 4, 0.06) == BN_OK) {
        rsm_frame g, l;
        bool gok = render_checked(&t, every_texel(true), &g), lok = render_checked(&t, every_texel(false), &l);
        if (gok && lok) test_against_references(&t, &s, &g, &l);
        if (gok) rsm_frame_free(&g);
        if (lok) rsm_frame_free(&l);
        rsm_settings rs = every_texel(true);
        rs.samples = 64, rs.r_max = 0.5f, rs.rotation_turns = 0.3f;
        if (render_checked(&t, rs, &g)) rsm_frame_free(&g);
        // The list pass (F = 4, interleaved pattern): a glossy receiver's list pixel averages 2 x 2 cells, a Lambertian
        // one gathers once (its image bit for bit that of before).
        rs.lowres = 4, rs.pattern = RSM_PATTERN_INTERLEAVED, rs.rotation_turns = 0;
        for (int gl = 1; gl >= 0; gl--) {
            rs.direct.gltf = gl;
            if (render_checked(&t, rs, &g)) rsm_frame_free(&g);
        }
        rsm_testbed_finish(&t, &ctx);
    } else {
        CHECK(false, "test bed");
    }
    scene_free(&s);
    gpu_test_finish(&ctx);
    return check_report();
}
