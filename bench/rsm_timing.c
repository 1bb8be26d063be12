#include "rsm_timing.h"

int bench_rsm_gather_times(gpu_context *ctx, rsm_renderer *r, const render_camera *cam, const char *label, int warmup, int frames,
                           double *out)
{
    int total = (warmup < 1 ? 1 : warmup) + frames, n = 0;
    for (int k = 0; k < total; k++) {
        VkCommandBuffer cmd = gpu_cmd_begin(ctx, label);
        rsm_frame_begin(ctx, r, cmd);
        rsm_record_gather(ctx, cmd, r, cam);
        double ms;
        if (gpu_cmd_submit_wait(ctx, cmd, &ms)) break;
        rsm_collect(ctx, r);
        if (k >= total - frames) out[n++] = ms;
    }
    return n;
}
