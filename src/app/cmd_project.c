// bounce project MAP --basis B --terms K: one environment map projected onto one spherical basis (src/basis, CPU
// double), with the reconstruction error and the time. docs/bases.md "bounce project" describes the output.
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "app/app.h"
#include "app/commands.h"
#include "basis/approx.h"
#include "core/json.h"
#include "core/util.h"
#include "image/envmap.h"

static const char *const project_basis_choices[] = {"sh", "haar", "zh", "sg", "pc", NULL};
static const char *const fit_choices[] = {"nnls", "ls", NULL};
static int opt_basis, opt_fit;
static long opt_terms, opt_order, opt_cube;
static double opt_exposure;
static const char *opt_reconstruct;
static bool opt_json, opt_terms_set;

static const cli_option project_opts[] = {
    {"basis", "sh|haar|zh|sg|pc", "the basis (default sh)", OPT_CHOICE, &opt_basis, 0, 0, project_basis_choices},
    {"terms", "K", "terms: sh L^2 coefficients; haar K kept (magnitude); zh lobes; sg lobes; pc 6 n^2 texels", OPT_INT,
     &opt_terms, 1, 6.0 * 512 * 512, NULL, &opt_terms_set},
    {"order", "L", "SH order the ZH lobes are fitted to (default 3)", OPT_INT, &opt_order, 1, 10, .scope = "zh"},
    {"fit", "nnls|ls", "SG amplitudes by non-negative or plain least squares (default nnls)", OPT_CHOICE, &opt_fit, 0, 0,
     fit_choices, .scope = "sg"},
    {"cube-size", "R", "texels per face side of the cube the map is resampled to (default 64; haar: a power of two 8..128)",
     OPT_INT, &opt_cube, 1, 512},
    {"reconstruct", "OUT.exr|OUT.png", "write the reconstruction as a lat-long (4R x 2R): EXR, or a tone-mapped PNG",
     OPT_STRING, &opt_reconstruct},
    {"exposure", "EV", "exposure of the PNG's tone mapping, in stops (default 0)", OPT_FLOAT, &opt_exposure, -30, 30},
    {"json", NULL, "print one JSON object instead of text", OPT_FLAG, &opt_json},
    {NULL},
};

static const cli_command project_cmd = {
    .name = "project",
    .usage = "MAP",
    .summary = "project an environment map onto one spherical basis (CPU, double) and measure the reconstruction",
    .details = "MAP: as for `bounce sh` (a lat-long .exr/.hdr, a cube map, white[:V], constant:R,G,B, sky[:...],\n"
               "studio[:...]). The map is resampled to a cube of --cube-size; the error figures are over that cube:\n"
               "relative L2 of the reconstruction, its minimum and the solid-angle fraction where it is negative.",
    .options = project_opts,
    .min_positional = 1,
    .max_positional = 1,
    .variant = &project_opts[0],
};

typedef struct project_run {
    const char *map;
    basis b;
    basis_approx_spec spec;
    uint32_t select_k;
    double *field, *coeffs, *recon;
    basis_field_error err;
    double init_ms, project_ms, reconstruct_ms;
} project_run;

static int write_reconstruction(const project_run *run)
{
    uint32_t r = run->b.cube_size;
    cubemap c;
    bn_result res = cubemap_alloc(&c, r, opt_reconstruct);
    if (res) return exit_code(res);
    for (uint32_t t = 0; t < run->b.texel_count; t++) {
        float *p = cubemap_at(&c, (int)(t / (r * r)), t % (r * r) % r, t % (r * r) / r);
        for (int ch = 0; ch < 3; ch++) p[ch] = (float)run->recon[(size_t)t * 3 + ch];
        p[3] = 1;
    }
    image ll;
    res = cubemap_to_latlong(&c, 4 * r, &ll);
    cubemap_free(&c);
    if (!res) {
        res = path_has_extension(opt_reconstruct, ".png")
                  ? png_write_preview(opt_reconstruct, &ll, (float)opt_exposure, g_cli.force)
                  : exr_write(opt_reconstruct, &ll, IMAGE_PIXEL_FLOAT, g_cli.force);
        image_free(&ll);
    }
    return exit_code(res);
}

static void print_json(const project_run *run)
{
    json_writer j;
    json_begin(&j, stdout, false);
    json_object_begin(&j);
    json_kstring(&j, "map", run->map);
    json_kstring(&j, "basis", basis_kind_name(run->spec.kind));
    json_kint(&j, "terms", run->spec.terms);
    if (run->spec.kind == BASIS_ZH) json_kint(&j, "order", run->spec.order);
    if (run->spec.kind == BASIS_SG) json_kstring(&j, "fit", fit_choices[opt_fit]);
    if (run->spec.kind == BASIS_SG) json_knumber(&j, "gram_condition", run->b.gram_condition);
    json_kint(&j, "cube_size", run->b.cube_size);
    json_kint(&j, "coefficient_count", run->select_k ? run->select_k : run->b.coeff_count);
    json_kint(&j, "bytes", (int64_t)basis_approx_bytes(&run->b, run->select_k, 3));
    json_key(&j, "coefficients");
    json_array_begin(&j);
    for (uint32_t i = 0; i < run->b.coeff_count; i++) {
        const double *c = run->coeffs + (size_t)i * 3;
        if (run->select_k && !c[0] && !c[1] && !c[2]) continue;
        json_array_begin(&j);
        if (run->select_k) json_number(&j, i);
        for (int ch = 0; ch < 3; ch++) json_number(&j, c[ch]);
        json_array_end(&j);
    }
    json_array_end(&j);
    json_key(&j, "error");
    json_object_begin(&j);
    json_knumber(&j, "relative_l2", run->err.rel_l2);
    json_knumber(&j, "min_value", run->err.min_value);
    json_knumber(&j, "negative_fraction", run->err.negative_fraction);
    json_object_end(&j);
    json_key(&j, "timing_ms");
    json_object_begin(&j);
    json_knumber(&j, "init", run->init_ms);
    json_knumber(&j, "project", run->project_ms);
    json_knumber(&j, "reconstruct", run->reconstruct_ms);
    json_object_end(&j);
    json_object_end(&j);
    json_end(&j);
}

static void print_text(const project_run *run)
{
    printf("%s on %s, %u terms (cube of %u): %u coefficients per channel, %llu bytes for RGB\n", run->map,
           basis_kind_name(run->spec.kind), run->spec.terms, run->b.cube_size,
           run->select_k ? run->select_k : run->b.coeff_count,
           (unsigned long long)basis_approx_bytes(&run->b, run->select_k, 3));
    if (run->spec.kind == BASIS_SG) printf("SG fit %s, Gram condition number %.4g\n", fit_choices[opt_fit], run->b.gram_condition);
    printf("reconstruction: relative L2 error %.6g, minimum %.6g, negative fraction %.4g\n", run->err.rel_l2,
           run->err.min_value, run->err.negative_fraction);
    printf("time: init %.3f ms, project %.3f ms, reconstruct %.3f ms (CPU, double)\n", run->init_ms, run->project_ms,
           run->reconstruct_ms);
}

static int project_run_all(project_run *run)
{
    image ll;
    bn_result r = envmap_check_spec(run->map);
    if (r || (r = envmap_open(run->map, 0, &ll))) return exit_code(r);
    basis_desc desc;
    r = basis_approx_desc(&run->spec, (uint32_t)opt_cube, "project: --terms", &desc, &run->select_k);
    double t0 = time_now_s();
    if (!r) r = basis_init(&run->b, &desc);
    run->init_ms = 1e3 * (time_now_s() - t0);
    if (r) {
        image_free(&ll);
        return exit_code(r);
    }
    run->field = bn_xcalloc((size_t)run->b.texel_count * 3, sizeof *run->field);
    run->recon = bn_xcalloc((size_t)run->b.texel_count * 3, sizeof *run->recon);
    run->coeffs = bn_xcalloc((size_t)run->b.coeff_count * 3, sizeof *run->coeffs);
    r = basis_field_from_latlong(&run->b, &ll, run->map, run->field);
    image_free(&ll);
    if (r) return exit_code(r);
    t0 = time_now_s();
    basis_project(&run->b, BASIS_LIGHT, run->field, 3, run->coeffs);
    if (run->select_k && run->select_k < run->b.coeff_count)
        r = basis_select(&run->b, BASIS_SELECT_MAGNITUDE, run->select_k, NULL, run->coeffs, 3, NULL, "project");
    double t1 = time_now_s();
    if (r) return exit_code(r);
    basis_reconstruct(&run->b, BASIS_LIGHT, run->coeffs, 3, run->recon);
    double t2 = time_now_s();
    run->project_ms = 1e3 * (t1 - t0), run->reconstruct_ms = 1e3 * (t2 - t1);
    basis_field_error_of(&run->b, run->field, run->recon, 3, &run->err);
    if (opt_reconstruct) return write_reconstruction(run);
    return EXIT_OK;
}

int cmd_project(int argc, char **argv)
{
    opt_basis = 0, opt_fit = 0, opt_terms = 0, opt_order = 3, opt_cube = 64, opt_exposure = 0;
    opt_reconstruct = NULL, opt_json = opt_terms_set = false;
    const char *pos[1];
    int npos, pr = cli_parse(&project_cmd, argc, argv, pos, &npos);
    if (pr) return pr == 1 ? EXIT_OK : EXIT_USAGE;
    if (!opt_terms_set) {
        log_error("project: --terms K is required");
        return EXIT_USAGE;
    }
    if (opt_reconstruct && !path_has_extension(opt_reconstruct, ".exr") && !path_has_extension(opt_reconstruct, ".png")) {
        log_error("%s: --reconstruct writes an .exr or a .png file", opt_reconstruct);
        return EXIT_USAGE;
    }
    static const basis_kind kinds[] = {BASIS_SH, BASIS_HAAR, BASIS_ZH, BASIS_SG, BASIS_PC};
    static project_run run;
    memset(&run, 0, sizeof run);
    run.map = pos[0];
    run.spec = (basis_approx_spec){.kind = kinds[opt_basis], .terms = (uint32_t)opt_terms, .order = (int)opt_order,
                                   .fit = opt_fit ? BASIS_FIT_LS : BASIS_FIT_NNLS};
    int code = EXIT_OK;
    if (opt_reconstruct) {
        bn_result r = out_file_not_input(opt_reconstruct, run.map);
        if (!r) r = out_file_check(opt_reconstruct, g_cli.force);
        code = exit_code(r);
    }
    if (code == EXIT_OK) code = project_run_all(&run);
    if (code == EXIT_OK && opt_json) print_json(&run);
    else if (code == EXIT_OK) print_text(&run);
    free(run.field), free(run.recon), free(run.coeffs);
    basis_finish(&run.b);
    return code;
}
