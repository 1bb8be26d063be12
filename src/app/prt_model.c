#include "app/prt_model.h"

#include <math.h>
#include <stdlib.h>

#include "prt/prt_noise.h"

bn_result prt_model_noise(gpu_context *ctx, const scene *sc, const prt_data *d, const prt_cache_use *u, float **noise)
{
    *noise = NULL;
    prt_settings ps = d->settings;
    ps.seed = prt_noise_partner_seed(ps.seed);
    ps.rays = prt_noise_partner_rays(ps.rays); // a quarter of the rays: its own cache entry (the settings key has the rays)
    prt_cache_use pu = u ? *u : (prt_cache_use){0};
    pu.path = NULL, pu.match_bounces = false;
    prt_data partner = {0};
    log_verbose("prt: the bake's noise from its partner bake (seed %#llx, %u rays, the same settings otherwise)", (unsigned long long)ps.seed,
                ps.rays);
    bn_result r = prt_load_or_bake(ctx, sc, &ps, &pu, &partner, NULL);
    if (!r) r = prt_noise_delta(d, &partner, "prt", noise);
    prt_data_free(&partner);
    return r;
}

bn_result prt_model_rays(gpu_context *ctx, const scene *sc, const prt_settings *s, const prt_cache_use *u, const sh_coeffs *full,
                         double target, uint32_t *rays, double *e0, bool *met)
{
    prt_settings ps = *s;
    ps.rays = PRT_NOISE_LADDER_MIN;
    prt_cache_use pu = u ? *u : (prt_cache_use){0};
    pu.path = NULL, pu.match_bounces = false; // the pilot lives in the cache folder, never in a file the user named
    prt_data pilot = {0};
    float *noise = NULL;
    bn_result r = prt_load_or_bake(ctx, sc, &ps, &pu, &pilot, NULL);
    if (!r) r = prt_model_noise(ctx, sc, &pilot, &pu, &noise);
    if (!r) {
        *e0 = prt_noise_error(&pilot, noise, full, full, NULL);
        *rays = prt_noise_rays(*e0, ps.rays, PRT_NOISE_SHARE * target, met);
        log_verbose("prt: the pilot bake at %u rays has a predicted noise of %.4g; %u rays are predicted to bring it to %.4g "
                    "(the noise's share of the target: %g x %g)", ps.rays, *e0, *rays, *e0 * sqrt((double)ps.rays / *rays),
                    PRT_NOISE_SHARE, target);
    }
    free(noise);
    prt_data_free(&pilot);
    return r;
}

bn_result prt_model_select(gpu_context *ctx, const scene *sc, const prt_data *d, const prt_cache_use *u, const sh_coeffs *full,
                           double target, bool nonneg, prt_selection *sel)
{
    float *noise = NULL;
    bn_result r = prt_model_noise(ctx, sc, d, u, &noise);
    if (!r) prt_select_model_noise(d, noise, full, target, nonneg, sel);
    free(noise);
    return r;
}

bn_result prt_model_choose(gpu_context *ctx, const scene *sc, prt_settings *s, const prt_cache_use *u, const sh_coeffs *full,
                           const prt_model_want *w, prt_data *d, prt_selection *sel, double *noise, bool *rays_met)
{
    double e0;
    *noise = NAN, *rays_met = true;
    bn_result r = BN_OK;
    if (w->choose_rays && w->pilot) r = prt_model_rays(ctx, sc, s, u, full, w->target, &s->rays, &e0, rays_met);
    while (!r) {
        float *delta = NULL;
        if (!(r = prt_load_or_bake(ctx, sc, s, u, d, NULL)) && !(r = prt_model_noise(ctx, sc, d, u, &delta)))
            prt_select_model_noise(d, delta, full, w->target, w->nonneg, sel);
        uint32_t next = 0;
        bool met = true;
        if (!r && w->choose_rays) {
            next = prt_noise_step(d, delta, full, w->target, w->nonneg, sel, noise, &met);
            *rays_met = met; // the rung kept's measured noise decides (the pilot's extrapolation was a bound)
            if (next)
                log_verbose("prt: the bake at %u rays has a measured noise of %.4g, above the noise's share %g x %g, which alone keeps "
                            "the target from being met; %u rays next (one rung up, measured in turn)",
                            s->rays, *noise, PRT_NOISE_SHARE, w->target, next);
            else
                log_verbose("prt: the ray ladder keeps %u rays (measured noise %.4g; the noise's share %g x %g)%s", s->rays, *noise,
                            PRT_NOISE_SHARE, w->target, met ? "" : ": it is above the share at the ladder's top rung");
        }
        free(delta);
        if (r || !next) break;
        prt_data_free(d);
        s->rays = next;
    }
    return r;
}
