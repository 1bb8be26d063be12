// Suite "roofline" (roofline.h; docs/benchmarks.md "Roofline"): the FMA and bandwidth probes, then the project's main
// GPU kernels, each set up through its pass's public functions (the same ones suites sh, haar, prt and rsm time),
// timed by its pass's own timer scope, with an analytic count of its FLOPs and compulsory bytes written next to it:
// achieved FLOP/s, bytes/s, arithmetic intensity and the fraction of each probe, and one roofline chart.
// Kernels: sh_project_latlong and sh_project_cube (float path, and the double path where the device has
// shaderFloat64), haar_transform, prt_shade (per-vertex diffuse relighting) and rsm_gather (every pixel, the sampled
// estimator); then (roofline_bake.c, roofline_glossy.c, roofline_haar_gather.c) the BVH traversal, the Haar and PRT
// bakes' kernels (diffuse, glossy, glTF), whose work is counted from the C twin's traversal of the same rays, and the
// Haar interreflection's gather.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/util.h"
#include "image/envmap.h"
#include "passes/camera.h"
#include "passes/cube_convert.h"
#include "passes/haar_light.h"
#include "passes/prt_render.h"
#include "passes/rsm.h"
#include "passes/sh_project.h"
#include "roofline.h"
#include "shared.h"
#include "support/rsm_eval.h"

// ---- SH projection of a lat-long map (sh_project_latlong.glsl, float path) ------------------------------------

// FLOPs of one projection dispatch (the reduction dispatch is not timed and not counted), order L, W x H texels:
//   per texel (the column loop): the Kahan sum of moment 0 (per channel y = v - comp, t = sum + y,
//     comp = (t - sum) - y: 4 adds, 12 in all), and for n = 1 .. L-1 the moments Mc_n and Ms_n, each f * table
//     (3 mul) into a Kahan sum (12): 12 + 30 (L - 1);
//   per row: for n = 0 .. L-1, sn *= st (n > 0: 1 mul) and wc, ws = sn * moments (6 mul); for l = n .. L-1 the
//     recurrence p = a (ct p1 - b p2) (l > n: 2 mul, 1 sub, 1 mul) and sh_acc_add(p1 wc) (3 mul, 3 adds into shared
//     memory), again for ws when n > 0;
//   per workgroup: each of the 3 L^2 partial sums adds SH_GPU_LANES values.
// No transcendental: cos and sin of n phi come from the table. Bytes: the RGBA32F texels (16 each), the geometry
// table (column and row terms) and the recurrence constants, whole, and the partial sums written.
// The double path (SH_DOUBLE 1) differs in the column loop only: plain sums (moment 0: 3 adds), and for L > 1 c2 =
// cp + cp (1), moment 1 (two f * c sums: 12), per moment n >= 2 the Chebyshev step of cos and sin (c2 cp - cq, c2 sp
// - sq: 4) and its two sums (12), and the column's rotation of (cos, sin) by the step (6): 3 + 19 + 16 (L - 2).
// Its FLOPs are double-precision ones, reported against the float FMA probe (no double probe is run): on a device
// whose double rate is a fraction of its float rate (1/2 on lavapipe's AVX2 vectors and on H100, 1/64 on most
// consumer GPUs) that fraction is the double path's ceiling.
static double sh_latlong_flop(uint32_t w, uint32_t h, int order, uint32_t groups, bool dbl)
{
    double row = 0;
    for (int n = 0; n < order; n++) {
        row += (n > 0) + 6;
        for (int l = n; l < order; l++) row += (l > n ? 4 : 0) + 6 + (n > 0 ? 6 : 0);
    }
    const double texel = dbl ? 3.0 + (order > 1 ? 19.0 + 16.0 * (order - 2) : 0) : 12.0 + 30.0 * (order - 1);
    return texel * w * h + row * h + 3.0 * order * order * SH_GPU_LANES * groups;
}

// The cube-map projection (sh_project_cube.glsl, float path), N x N x 6 texels in 3 Q^2 octets (Q = (N + 1) / 2:
// a quadrant texel of the positive face of an axis with its mirrors and the opposite face's), ceil(L/2) passes over
// every octet, each running two orders m_a = p and m_b = L-1-p (slots r < nsteps = na + nb). Per octet and pass: the
// centre direction (sc = 2 (x + 1/2) / N - 1: 4; d = f0 + sc f1: 6; d *= 1 / sqrt(d.d): 10), the 8 signed sums
// (3 butterfly stages of 4 RGB add/sub pairs: 72), their weighting by Omega (1 + 8 x 3), the powers (x + i y)^m of
// both orders by binary powering (sh_zpow: 5 per bit for the squaring, 4 bits, and 6 per set bit of m), and per slot
// the recurrence (4, except at its two starts) and the two sums (p1 * c) * w (7 each). Per quadrant row and pass:
// each slot's RGB sums into shared memory (3 adds, 6 when m > 0); per row: tc (4); per workgroup: the partial sums
// (SH_GPU_LANES adds each). Bytes: the texels once (16 each: every pass re-reads them, from the caches), the
// solid-angle quadrant table, the constants, the partial sums written.
static double sh_cube_flop(uint32_t n, int order, uint32_t groups)
{
    const double q = (n + 1) / 2;
    double octet = 0, row = 4;
    for (int pass = 0; pass < (order + 1) / 2; pass++) {
        const int ma = pass, mb = order - 1 - pass, na = order - ma, nb = mb > ma ? order - mb : 0;
        octet += 20 + 72 + 25 + (20 + 6 * __builtin_popcount((unsigned)ma)) + (20 + 6 * __builtin_popcount((unsigned)(nb > 0 ? mb : 0)));
        for (int r = 0; r < na + nb; r++) {
            octet += 14 + (r > 0 && r != na ? 4 : 0);
            row += (r < na ? ma : mb) > 0 ? 6 : 3;
        }
    }
    return 3.0 * q * q * octet + 3.0 * q * row + 3.0 * order * order * SH_GPU_LANES * groups;
}

typedef struct sh_run {
    sh_gpu_projector *p;
    sh_gpu_projection *j;
    const gpu_image *img;
} sh_run;

static void sh_record(gpu_context *ctx, VkCommandBuffer cmd, void *user)
{
    sh_run *s = user;
    gpu_timer_frame_begin(ctx, &s->p->timer, cmd);
    sh_gpu_projection_record(ctx, cmd, s->p, s->j, s->img);
}

static double sh_collect(gpu_context *ctx, void *user)
{
    sh_run *s = user;
    gpu_timer_collect(ctx, &s->p->timer);
    return gpu_timer_ms(&s->p->timer, SH_GPU_PROJECT);
}

// One projection row: img of source `src` (w x h lat-long, or faces of w x w). The cube's count holds for both
// precisions (sh_project_cube.glsl has the same operations in REAL).
static void sh_row(bench *b, const roofline_probes *pr, roofline_span *sp, sh_gpu_projector *p, sh_gpu_source src, const gpu_image *img, int order,
                   bool dbl)
{
    sh_gpu_projection j;
    if (sh_gpu_projection_create(b->ctx, p, src, order, img->width, img->height, &j)) return;
    const bool cube = src == SH_GPU_CUBE;
    const double texels = cube ? 6.0 * img->width * img->width : (double)img->width * img->height;
    const double flop = cube ? sh_cube_flop(img->width, order, j.group_count) : sh_latlong_flop(img->width, img->height, order, j.group_count, dbl);
    const double bytes = 16.0 * texels + (double)j.geometry.size + (double)p->consts.size + (double)j.partials.size;
    bench_begin(b, "roofline.kernel");
    bench_param_num(b, cube ? "face" : "width", img->width);
    bench_param_num(b, "height", img->height);
    bench_param_num(b, "order", order);
    bench_param_str(b, "precision", dbl ? "double (FLOPs in double, against the float FMA probe)" : "float");
    sh_run run = {p, &j, img};
    const char *kernel = cube ? dbl ? "sh_project_cube_double" : "sh_project_cube" : dbl ? "sh_project_latlong_double" : "sh_project_latlong";
    roofline_kernel_row(b, kernel, pr, &(roofline_kernel){sh_record, sh_collect, &run}, flop, bytes, sp);
    sh_gpu_projection_destroy(b->ctx, &j);
}

// Both paths where the device has shaderFloat64 (the double path: docs/sh.md "GPU projection"); the float path alone
// where it has not (the rows say so).
static void measure_sh(bench *b, const roofline_probes *pr, roofline_span *sp)
{
    gpu_context *ctx = b->ctx;
    const uint32_t n = b->smoke ? 32 : 256, w = 4 * n; // the lat-long envmap_open makes of an n^2 cube, and the cube
    const int order = b->smoke ? 3 : 10;
    sh_gpu_projector p[2];
    const int paths = ctx->shader_float64 ? 2 : 1;
    bool have_p[2] = {false, false};
    for (int i = 0; i < paths; i++) have_p[i] = !sh_gpu_projector_create(ctx, i ? SH_GPU_DOUBLE : SH_GPU_FLOAT, &p[i]);
    if (!ctx->shader_float64) printf("  the device has no shaderFloat64: no double-precision SH rows\n");
    cube_converter cc;
    bool have_cc = !cube_convert_create(ctx, &cc);
    image img = {0};
    gpu_image ll = {0}, cube = {0};
    if (have_cc && !envmap_sky_generate(&envmap_sky_default, w, &img) && !sh_gpu_upload_latlong(ctx, &img, "roofline.latlong", &ll)) {
        for (int i = 0; i < paths; i++)
            if (have_p[i]) sh_row(b, pr, sp, &p[i], SH_GPU_LATLONG, &ll, order, i == 1);
        if (!cube_convert_image_create(ctx, n, "roofline.cube", &cube) && !cube_convert_run(ctx, &cc, &ll, &cube, 0, NULL))
            for (int i = 0; i < paths; i++)
                if (have_p[i]) sh_row(b, pr, sp, &p[i], SH_GPU_CUBE, &cube, order, i == 1);
    }
    gpu_image_destroy(ctx, &cube);
    gpu_image_destroy(ctx, &ll);
    image_free(&img);
    if (have_cc) cube_convert_destroy(ctx, &cc);
    for (int i = 0; i < paths; i++)
        if (have_p[i]) sh_gpu_projector_destroy(ctx, &p[i]);
}

// ---- Haar transform of a cube (haar_transform.comp) -----------------------------------------------------------

// Dispatch d starts from an n x n grid of averages per face (the cube's texels first) and, with tiles of t x t,
// leaves (n/t)^2. A tile takes sum over its levels (m/2)^2 = (t^2 - 1) / 3 blocks of 2 x 2; a block is 8 vec3
// (a +- b) r steps: 8 x (3 add + 3 mul) = 48 FLOP. Bytes: 6 n^2 vec4 read (the RGBA32F image or the averages
// buffer) and 6 n^2 vec4 written (3 details per block, one average per tile), 16 bytes each.
static void haar_count(uint32_t R, uint32_t tile, double *flop, double *bytes)
{
    *flop = *bytes = 0;
    for (uint32_t n = R; n > 1;) {
        const uint32_t t = n < tile ? n : tile;
        const double tiles = 6.0 * (n / t) * (n / t);
        *flop += 48.0 * tiles * ((double)t * t - 1) / 3;
        *bytes += 2 * 16.0 * 6 * n * n;
        n /= t;
    }
}

typedef struct haar_run {
    haar_light_pass *p;
    haar_lighting *l;
} haar_run;

static void haar_record(gpu_context *ctx, VkCommandBuffer cmd, void *user)
{
    haar_run *h = user;
    gpu_timer_frame_begin(ctx, &h->p->timer, cmd);
    haar_light_record_transform(ctx, cmd, h->p, h->l, &h->l->cube);
}

static double haar_collect(gpu_context *ctx, void *user)
{
    haar_run *h = user;
    gpu_timer_collect(ctx, &h->p->timer);
    return gpu_timer_ms(&h->p->timer, HAAR_GPU_TRANSFORM);
}

static void measure_haar(bench *b, const roofline_probes *pr, roofline_span *sp)
{
    gpu_context *ctx = b->ctx;
    const uint32_t R = b->smoke ? 16 : 128;
    haar_light_pass p;
    if (haar_light_pass_create(ctx, 1, &p)) return;
    image img = {0};
    gpu_image ll = {0};
    haar_lighting l;
    bool made = false;
    if (!envmap_sky_generate(&envmap_sky_default, 4 * R, &img) && !sh_gpu_upload_latlong(ctx, &img, "roofline.latlong", &ll) &&
        !haar_lighting_create(ctx, &(haar_lighting_desc){.name = "roofline.haar", .cube_size = R}, &l)) {
        made = true;
        // One whole run fills l.cube from the map (what the timed transforms read).
        if (!haar_light_run(ctx, &p, &l, &ll, NULL, BASIS_SELECT_MAGNITUDE, 6, "roofline", NULL)) {
            double flop, bytes;
            haar_count(R, l.tile, &flop, &bytes);
            bench_begin(b, "roofline.kernel");
            bench_param_num(b, "cube_size", R);
            bench_param_num(b, "tile", l.tile);
            haar_run run = {&p, &l};
            roofline_kernel_row(b, "haar_transform", pr, &(roofline_kernel){haar_record, haar_collect, &run}, flop, bytes, sp);
        }
    }
    if (made) haar_lighting_destroy(ctx, &l);
    gpu_image_destroy(ctx, &ll);
    image_free(&img);
    haar_light_pass_destroy(ctx, &p);
}

// ---- PRT per-vertex relighting (prt_shade.comp, diffuse, one channel) ----------------------------------------

// Per vertex, K = L^2 coefficients: d += light_k * vec3(t_k) (3 mul + 3 add) for each k: 6 K FLOP. Bytes: the
// transport (K floats per vertex), the lighting block (K vec4, once) and D written (one vec4 per vertex); the
// parameter block's other fields (under 100 bytes) are left out.
typedef struct prt_run {
    prt_renderer *r;
    const gpu_scene *g;
    const gpu_environment *env;
    const render_camera *cam;
} prt_run;

static void prt_record_run(gpu_context *ctx, VkCommandBuffer cmd, void *user)
{
    prt_run *p = user;
    gpu_timer_frame_begin(ctx, &p->r->timer, cmd);
    prt_record(ctx, cmd, p->r, p->g, p->env, p->cam);
}

static double prt_collect(gpu_context *ctx, void *user)
{
    prt_run *p = user;
    gpu_timer_collect(ctx, &p->r->timer);
    return gpu_timer_ms(&p->r->timer, PRT_SHADE);
}

// The transport is synthetic (a constant): the shading's cost does not depend on its values, and a bake of this
// size would take minutes. The mesh is prt-object subdivided to the vertex budget (the bake's own subdivision).
static void measure_prt(bench *b, const roofline_probes *pr, roofline_span *sp)
{
    gpu_context *ctx = b->ctx;
    scene s;
    if (scene_builtin("prt-object", &s)) return;
    prt_data d = {0};
    prt_settings_default(&d.settings, PRT_SHADOWED);
    d.settings.order = b->smoke ? 3 : 6;
    d.channels = 1;
    gpu_scene g = {0};
    gpu_environment env = {0};
    render_camera cam;
    prt_renderer r;
    bool have_g = false, have_env = false, have_r = false;
    if (prt_mesh_build(&s, b->smoke ? 0 : 1e-4f, b->smoke ? 0 : 1u << 19, &d.mesh) || prt_data_alloc(&d)) goto out;
    const size_t nk = (size_t)d.settings.order * d.settings.order;
    for (size_t i = 0; i < nk * d.mesh.vertex_count; i++) d.diffuse[i] = 0.5f;
    have_g = !gpu_scene_create(ctx, &s, &g);
    have_env = have_g && !gpu_environment_create(ctx, NULL, 1, &env);
    if (!have_env || camera_from_scene(&s, 0, b->width, b->height, &cam)) goto out;
    have_r = !prt_renderer_create(ctx, &d, &(prt_render_settings){.width = b->width, .height = b->height, .shading = PRT_SHADING_VERTEX}, &r);
    if (!have_r) goto out;
    sh_coeffs light;
    sh_coeffs_zero(&light, d.settings.order);
    for (size_t k = 0; k < nk; k++) light.c[k][0] = light.c[k][1] = light.c[k][2] = 1.0 / (double)(k + 1);
    prt_renderer_set_lighting(&r, &light);
    const double v = d.mesh.vertex_count;
    const double flop = 6.0 * (double)nk * v, bytes = 4.0 * (double)nk * v + 16.0 * (double)nk + 16.0 * v;
    bench_begin(b, "roofline.kernel");
    bench_param_str(b, "scene", "prt-object");
    bench_param_num(b, "vertices", v);
    bench_param_num(b, "order", d.settings.order);
    bench_param_num(b, "channels", 1);
    prt_run run = {&r, &g, &env, &cam};
    roofline_kernel_row(b, "prt_shade", pr, &(roofline_kernel){prt_record_run, prt_collect, &run}, flop, bytes, sp);
out:
    if (have_r) prt_renderer_destroy(ctx, &r);
    if (have_env) gpu_environment_destroy(ctx, &env);
    if (have_g) gpu_scene_destroy(ctx, &g);
    prt_data_free(&d);
    scene_free(&s);
}

// ---- RSM gather (rsm_gather.comp, MODE FULL: every pixel, the sampled estimator, fixed pattern) ---------------

// FLOPs of one FULL dispatch with N samples per light, `lights` RSM layers, `covered` pixels of P that see a surface:
//   covered pixel: normalize(n) (dot 5, inversesqrt 1, 3 mul = 9); cos, sin of 2 pi turns (1 mul + 2 transcendental);
//     per light rsm_project (the 4x4 matrix times (x, 1): 16 mul + 12 add, xy / w: 2 div, * 0.5 + 0.5: 4 = 34), per
//     sample 43 (uv: the rotation 4 mul + 2 add, * r_max 2, + st 2; floor(uv S) 2 mul; a_p * ck 1; rsm_texel_term:
//     d 3, d.d 5, n_p.d 5, n.d 5, w q max max 3, d2 (d2 + a) 2, the division 1, k * colour 3; El += 3), then
//     El *= C (3) and E += El * colour (6); E / pi (3); write_pixel: K * albedo / pi * E (9) + direct (3);
//   uncovered pixel: direct + 0 (3).
// Bytes: G-buffer position (RGBA32F), albedo (RGBA16F) and direct light (RGBA32F) of every pixel, the normal
// (RGBA16F) of covered ones, the output written (RGBA32F); every texel of each RSM layer (position RGBA32F, normal
// and flux RGBA32UI: the pattern of radius 0.7 around the pixels' projections reaches the whole map), the sample
// table (16 bytes per sample), the lights (128 bytes each) and the parameter block (112 bytes).
static void rsm_count(double pixels, double covered, uint32_t n, uint32_t lights, uint32_t S, double *flop, double *bytes)
{
    const double per_covered = 9 + 3 + lights * (34 + 43.0 * n + 9) + 3 + 12;
    *flop = covered * per_covered + (pixels - covered) * 3;
    *bytes = pixels * (16 + 8 + 16 + 16) + covered * 8 + (double)lights * S * S * 32 + 16.0 * n + 128.0 * lights + 112;
}

typedef struct rsm_run {
    rsm_renderer *r;
    const render_camera *cam;
} rsm_run;

static void rsm_record_run(gpu_context *ctx, VkCommandBuffer cmd, void *user)
{
    rsm_run *p = user;
    rsm_frame_begin(ctx, p->r, cmd);
    rsm_record_gather(ctx, cmd, p->r, p->cam);
}

static double rsm_collect_run(gpu_context *ctx, void *user)
{
    rsm_run *p = user;
    rsm_collect(ctx, p->r);
    return gpu_timer_ms(&p->r->timer, RSM_GATHER);
}

static void measure_rsm(bench *b, const roofline_probes *pr, roofline_span *sp)
{
    gpu_context *ctx = b->ctx;
    scene s;
    if (scene_builtin("cornell", &s)) return;
    gpu_scene g = {0};
    gpu_environment env = {0};
    render_camera cam;
    rsm_renderer r;
    rsm_frame f = {0};
    bool have_g = !gpu_scene_create(ctx, &s, &g), have_env = false, have_r = false;
    have_env = have_g && !gpu_environment_create(ctx, NULL, 1, &env);
    if (!have_env || camera_from_scene(&s, 0, b->width, b->height, &cam)) goto out;
    const rsm_settings st = {.width = b->width, .height = b->height, .rsm_size = b->smoke ? 64 : RSM_DEFAULT_SIZE,
                             .samples = b->smoke ? 16 : 160, .r_max = 0.7f, .indirect_scale = 1, .lowres = 1,
                             .pattern = RSM_PATTERN_FIXED, .filter = RSM_FILTER_NONE, .sampling = RSM_SAMPLING_PATTERN,
                             .direct = {.shadow_size = b->smoke ? 256 : 1024, .pcf_radius = 1}};
    have_r = !rsm_create(ctx, &g, &st, &r);
    // One whole frame: the G-buffer, direct light and RSM layers the timed gathers read, and the covered pixels.
    if (!have_r || rsm_frame_render(ctx, &r, &g, &env, &cam, &f)) goto out;
    double covered = 0;
    const double pixels = (double)f.width * f.height;
    for (size_t i = 0; i < (size_t)f.width * f.height; i++) covered += f.position[4 * i + 3] != 0 && f.albedo[4 * i + 3] != 0;
    double flop, bytes;
    rsm_count(pixels, covered, st.samples, r.light_count, st.rsm_size, &flop, &bytes);
    bench_begin(b, "roofline.kernel");
    bench_param_str(b, "scene", "cornell");
    bench_param_num(b, "width", st.width);
    bench_param_num(b, "height", st.height);
    bench_param_num(b, "covered_pixels", covered);
    bench_param_num(b, "samples", st.samples);
    bench_param_num(b, "rsm_size", st.rsm_size);
    bench_param_num(b, "lights", r.light_count);
    rsm_run run = {&r, &cam};
    roofline_kernel_row(b, "rsm_gather", pr, &(roofline_kernel){rsm_record_run, rsm_collect_run, &run}, flop, bytes, sp);
out:
    rsm_frame_free(&f);
    if (have_r) rsm_destroy(ctx, &r);
    if (have_env) gpu_environment_destroy(ctx, &env);
    if (have_g) gpu_scene_destroy(ctx, &g);
    scene_free(&s);
}

void bench_suite_roofline(bench *b)
{
    roofline_probes p;
    if (roofline_probe_run(b, &p)) {
        printf("  the probes failed: no kernel is measured against them\n");
        return;
    }
    roofline_span sp = {INFINITY, 0};
    measure_sh(b, &p, &sp);
    measure_haar(b, &p, &sp);
    measure_prt(b, &p, &sp);
    measure_rsm(b, &p, &sp);
    roofline_measure_bake(b, &p, &sp);
    if (sp.hi > 0) roofline_roofs(b, &p, sp.lo, sp.hi);
}
