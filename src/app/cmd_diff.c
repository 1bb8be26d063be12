// bounce diff A.exr B.exr: error metrics of a test image A against a reference B (image/metrics.h,
// docs/metrics.md), as text or one JSON object, with an optional mask and a false-colour error heatmap.
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "app/app.h"
#include "app/commands.h"
#include "core/json.h"
#include "core/util.h"
#include "image/metrics.h"

static void print_text(const char *a, const char *b, const char *mask, const image_metrics *m, const char *heatmap,
                       double heatmap_scale)
{
    printf("test               %s\nreference          %s\n", a, b);
    printf("size               %ux%u, channels %s\n", m->width, m->height, metrics_channel_names[m->channel]);
    printf("pixels             %llu of %llu", (unsigned long long)m->pixels, (unsigned long long)m->width * m->height);
    if (mask) printf(" (mask %s)", mask);
    printf("\nrmse               %.9g\n", m->rmse);
    printf("rel_mse            %.9g   (eps %g)\n", m->rel_mse, METRICS_REL_MSE_EPS);
    printf("mae                %.9g\n", m->mae);
    printf("smape              %.9g   (eps %g)\n", m->smape, METRICS_SMAPE_EPS);
    printf("max_abs            %.9g   at x %u, y %u, %s\n", m->max_abs, m->max_pixel.x, m->max_pixel.y,
           metrics_channel_label(m->channel, m->max_pixel.channel));
    if (isfinite(m->psnr_tonemapped_db)) printf("psnr_tonemapped_db %.4f", m->psnr_tonemapped_db);
    else printf("psnr_tonemapped_db inf (identical tone-mapped codes)");
    printf("   (exposure %g EV, 8-bit, peak 255)\n", m->exposure_ev);
    printf("nonfinite_test     %llu\nnonfinite_ref      %llu\n", (unsigned long long)m->nonfinite_test,
           (unsigned long long)m->nonfinite_ref);
    if (heatmap)
        printf("heatmap            %s   (viridis, 0 .. %.9g = mean |a-b| over channels)\n", heatmap, heatmap_scale);
}

int cmd_diff(int argc, char **argv)
{
    static const char *mask_path, *heatmap, *layer, *ref_layer;
    static bool json;
    static double exposure, heatmap_scale;
    static int channel;
    static const cli_option opts[] = {
        {"mask", "M.exr", "compare only where the mask's alpha (or its first channel without alpha) is > 0.5",
         OPT_STRING, &mask_path},
        {"layer", "NAME", "compare layer NAME of A (e.g. indirect of render --aov) instead of its main channels", OPT_STRING, &layer},
        {"ref-layer", "NAME", "the same for the reference B", OPT_STRING, &ref_layer},
        {"json", NULL, "print one JSON object instead of text", OPT_FLAG, &json},
        {"heatmap", "OUT.png", "write a false-colour (viridis) image of the per-pixel error", OPT_STRING, &heatmap},
        {"heatmap-scale", "E", "error shown as the top colour (default: the largest per-pixel error)", OPT_FLOAT,
         &heatmap_scale, 1e-30, 1e30},
        {"exposure", "EV", "exposure of the tone mapping behind the PSNR, in stops (default 0)", OPT_FLOAT, &exposure,
         -30, 30},
        {"channel", "C", "compare R, G, B, or the luminance Y; default rgb", OPT_CHOICE, &channel, 0, 0,
         metrics_channel_names},
        {NULL},
    };
    static const cli_command c = {
        .name = "diff", .usage = "A.exr B.exr",
        .summary = "error metrics of a test image A against a reference B",
        .details = "Prints RMSE, relative MSE, MAE, sMAPE, the largest error and its pixel, the PSNR of the tone-mapped\n"
                   "images and the number of compared pixels (formulas: docs/metrics.md). The images must have the\n"
                   "same size. NaN/Inf samples are read as 0 and counted.",
        .options = opts, .min_positional = 2, .max_positional = 2};
    mask_path = heatmap = layer = ref_layer = NULL;
    json = false;
    exposure = heatmap_scale = 0;
    channel = METRICS_RGB;
    const char *pos[2];
    int npos, pr = cli_parse(&c, argc, argv, pos, &npos);
    if (pr) return pr == 1 ? EXIT_OK : EXIT_USAGE;
    bn_result r;
    if (heatmap && !path_has_extension(heatmap, ".png")) {
        log_error("diff: --heatmap %s: expected a .png file name", heatmap);
        return EXIT_USAGE;
    }
    if (!heatmap && cli_given(&heatmap_scale)) {
        log_error("diff: --heatmap-scale applies only with --heatmap OUT.png");
        return EXIT_USAGE;
    }

    image a = {0}, b = {0};
    metrics_mask mask = {0};
    image_load_info ia, ib;
    metrics_options mo = {.channel = (metrics_channel)channel, .exposure_ev = (float)exposure, .test_name = pos[0],
                          .ref_name = pos[1], .mask_name = mask_path};
    image_metrics m;
    double scale_used = 0;
    if ((r = image_load(pos[0], layer, &a, &ia))) goto done;
    if ((r = image_load(pos[1], ref_layer, &b, &ib))) goto done;
    if (mask_path && (r = metrics_mask_load(mask_path, &mask))) goto done;
    // The inputs first (a missing input is reported as missing, whatever exists at --heatmap), then the output.
    if (heatmap && ((r = out_file_not_input(heatmap, pos[0])) || (r = out_file_not_input(heatmap, pos[1])) ||
                    (r = out_file_not_input(heatmap, mask_path)) || (r = out_file_check(heatmap, g_cli.force))))
        goto done;
    if ((r = metrics_compute(&a, &b, mask_path ? &mask : NULL, &mo, &m))) goto done;
    // The loader replaced the files' NaN/Inf samples by 0 before metrics_compute saw them: count them here.
    m.nonfinite_test += ia.nonfinite_replaced;
    m.nonfinite_ref += ib.nonfinite_replaced;
    if (heatmap && (r = metrics_heatmap_write(heatmap, &a, &b, mask_path ? &mask : NULL, &mo, heatmap_scale, g_cli.force,
                                              &scale_used)))
        goto done;

    if (json) {
        json_writer j;
        json_begin(&j, stdout, true);
        json_object_begin(&j);
        json_kstring(&j, "test", pos[0]);
        json_kstring(&j, "reference", pos[1]);
        if (layer) json_kstring(&j, "test_layer", layer);
        if (ref_layer) json_kstring(&j, "reference_layer", ref_layer);
        json_key(&j, "mask");
        if (mask_path) json_string(&j, mask_path);
        else json_null(&j);
        metrics_json_fields(&j, &m);
        if (heatmap) {
            json_kstring(&j, "heatmap", heatmap);
            json_knumber(&j, "heatmap_scale", scale_used);
        }
        json_object_end(&j);
        json_end(&j);
    } else {
        print_text(pos[0], pos[1], mask_path, &m, heatmap, scale_used);
    }
    if (fflush(stdout) != 0) {
        log_error("diff: cannot write the output");
        r = BN_EFAIL;
    }
done:
    image_free(&a);
    image_free(&b);
    metrics_mask_free(&mask);
    return exit_code(r);
}
