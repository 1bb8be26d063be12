// Timed scopes: query 2*scope of a slot holds the begin timestamp, 2*scope+1 the end. A slot's results are read
// when the slot comes round again (its submission is then long finished) or explicitly after its fence, so
// reading never stalls the GPU. On lavapipe each timestamp is a flush and some passes report spans far shorter
// than their wall time (platform-notes.md 3): callers also record wall time per submit.
#include <math.h>
#include <string.h>

#include "gpu/gpu.h"

bn_result gpu_timer_create(gpu_context *ctx, const gpu_timer_desc *desc, gpu_timer *out)
{
    BN_CHECKF(desc->name, "every GPU object needs a name");
    BN_CHECK(desc->scope_count <= GPU_TIMER_MAX_SCOPES);
    memset(out, 0, sizeof *out);
    out->names = desc->scope_names;
    out->scope_count = desc->scope_count;
    out->slots = desc->slots ? desc->slots : 1;
    BN_CHECK(out->slots <= GPU_TIMER_MAX_SLOTS);
    for (uint32_t i = 0; i < GPU_TIMER_MAX_SCOPES; i++) out->ms[i] = NAN;
    out->enabled = ctx->timestamps;
    if (!out->enabled) return BN_OK;
    VkQueryPoolCreateInfo ci = {.sType = VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO,
                                .queryType = VK_QUERY_TYPE_TIMESTAMP,
                                .queryCount = 2 * out->scope_count * out->slots};
    VkResult r = vkCreateQueryPool(ctx->device, &ci, NULL, &out->pool);
    if (r != VK_SUCCESS) {
        log_error("%s: cannot create a query pool: %s", desc->name, gpu_result_string(r));
        return BN_EFAIL;
    }
    gpu_set_name(ctx, VK_OBJECT_TYPE_QUERY_POOL, (uint64_t)out->pool, desc->name);
    vkResetQueryPool(ctx->device, out->pool, 0, ci.queryCount); // core 1.2 (hostQueryReset): queries start reset
    out->slot = out->slots - 1; // the first frame_begin moves to slot 0
    return BN_OK;
}

void gpu_timer_destroy(gpu_context *ctx, gpu_timer *t)
{
    if (t->pool) vkDestroyQueryPool(ctx->device, t->pool, NULL);
    memset(t, 0, sizeof *t);
}

static void read_slot(gpu_context *ctx, gpu_timer *t, uint32_t slot, bool wait)
{
    if (!t->enabled || !t->recorded[slot]) return;
    for (uint32_t s = 0; s < t->scope_count; s++) {
        if (!t->written[slot][s]) continue;
        uint64_t v[4]; // begin, begin availability, end, end availability
        uint32_t first = 2 * (slot * t->scope_count + s);
        VkQueryResultFlags flags = VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WITH_AVAILABILITY_BIT;
        if (wait) flags |= VK_QUERY_RESULT_WAIT_BIT;
        VkResult r = vkGetQueryPoolResults(ctx->device, t->pool, first, 2, sizeof v, v, 2 * sizeof(uint64_t), flags);
        if ((r == VK_SUCCESS || r == VK_NOT_READY) && v[1] && v[3]) {
            uint64_t d = (v[2] - v[0]) & ctx->timestamp_mask;
            t->ms[s] = 1e-6 * (double)d * ctx->timestamp_period_ns;
        }
    }
    t->recorded[slot] = false;
    memset(t->written[slot], 0, sizeof t->written[slot]);
}

void gpu_timer_frame_begin(gpu_context *ctx, gpu_timer *t, VkCommandBuffer cmd)
{
    if (!t->enabled) return;
    t->slot = (t->slot + 1) % t->slots;
    read_slot(ctx, t, t->slot, false);
    vkCmdResetQueryPool(cmd, t->pool, 2 * t->slot * t->scope_count, 2 * t->scope_count);
    t->recorded[t->slot] = true;
}

void gpu_timer_begin(const gpu_context *ctx, gpu_timer *t, VkCommandBuffer cmd, uint32_t scope)
{
    BN_CHECK(scope < t->scope_count);
    gpu_label_begin(ctx, cmd, t->names[scope]);
    if (!t->enabled || !t->recorded[t->slot]) return;
    // A query is written once between resets (the validation layer checks this too).
    BN_CHECKF(!t->written[t->slot][scope], "timer scope %s opened twice in one frame", t->names[scope]);
    vkCmdWriteTimestamp2(cmd, VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, t->pool, 2 * (t->slot * t->scope_count + scope));
}

void gpu_timer_end(const gpu_context *ctx, gpu_timer *t, VkCommandBuffer cmd, uint32_t scope)
{
    BN_CHECK(scope < t->scope_count);
    if (t->enabled && t->recorded[t->slot]) {
        vkCmdWriteTimestamp2(cmd, VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, t->pool, 2 * (t->slot * t->scope_count + scope) + 1);
        t->written[t->slot][scope] = true;
    }
    gpu_label_end(ctx, cmd);
}

void gpu_timer_collect(gpu_context *ctx, gpu_timer *t) { read_slot(ctx, t, t->slot, true); }
