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
    prt_settings ps = *s, cs;
    ps.rays = PRT_NOISE_LADDER_MIN;
    prt_cache_use pu = u ? *u : (prt_cache_use){0};
    pu.path = NULL, pu.match_bounces = false; // the pilot lives in the cache folder, never in a file the user named
    prt_data pilot = {0}, coarse = {0};
    float *noise = NULL, *noise_c = NULL;
    *met = true;
    bn_result r = prt_load_or_bake(ctx, sc, &ps, &pu, &pilot, NULL);
    if (!r) r = prt_model_noise(ctx, sc, &pilot, &pu, &noise); // the equal-rays partner (prt_noise_partner_rays(64))
    // The fall (prt_noise_fall): a second partner at a quarter of the pilot's rays, the partner's seed (independent
    // of the pilot's rays; a sixteenth of a 1024-ray bake).
    cs = ps, cs.rays = PRT_NOISE_FALL_RAYS, cs.seed = prt_noise_partner_seed(ps.seed);
    if (!r) r = prt_load_or_bake(ctx, sc, &cs, &pu, &coarse, NULL);
    if (!r) r = prt_noise_delta(&pilot, &coarse, "prt", &noise_c);
    if (!r) {
        const double m = (double)ps.rays / cs.rays, budget = PRT_NOISE_SHARE * target;
        double ec = prt_noise_error(&pilot, noise_c, full, full, NULL);
        *e0 = prt_noise_error(&pilot, noise, full, full, NULL);
        double alpha = prt_noise_fall(*e0, ec, m);
        // What a rung S above the pilot will measure: its partner is at a quarter of its rays (the same ratio m as
        // ec's: the measurement's over-estimate sqrt((1 + m^alpha) / (1 + m)) is in ec already), ec (64 / S)^(alpha
        // / 2). The pilot's own rung is measured against the equal partner, *e0. (The 128-ray rung's partner is at
        // m = 2, a smaller over-estimate: that rung's prediction is conservative.)
        *rays = !(*e0 > budget) ? ps.rays : prt_noise_rays(ec, ps.rays, alpha, budget, met);
        log_verbose("prt: the pilot bake at %u rays has a predicted noise of %.4g (%.4g against its %u-ray partner: the variance "
                    "falls as S^-%.2f); %u rays are predicted to bring it to %.4g (the noise's share of the target: %g x %g)",
                    ps.rays, *e0, ec, cs.rays, alpha, *rays, *rays == ps.rays ? *e0 : ec * pow((double)ps.rays / *rays, alpha / 2),
                    PRT_NOISE_SHARE, target);
    }
    free(noise), free(noise_c);
    prt_data_free(&pilot), prt_data_free(&coarse);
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
