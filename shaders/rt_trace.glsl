// Traces a buffer of rays against the BVH (closest or any hit) and writes one rt_hit per ray: the GPU twin of
// rt_trace_rays() in src/rt/bvh.h. Bindings, push constants and layouts: section "rt" of shared.h.
// The body of rt_trace.comp (double-precision edge re-evaluation) and rt_trace_f.comp (RT_NO_FP64, for devices
// without shaderFloat64); src/passes/rt_gpu.c picks one.
#include "shared.h"
#define RT_NODES_BINDING RT_TRACE_BINDING_NODES
#define RT_TRIS_BINDING RT_TRACE_BINDING_TRIS
#include "rt_bvh.glsl"

layout(local_size_x = RT_TRACE_LOCAL_SIZE) in;
layout(std430, set = 0, binding = RT_TRACE_BINDING_RAYS) readonly buffer rays_buffer { rt_ray rays[]; };
layout(std430, set = 0, binding = RT_TRACE_BINDING_HITS) writeonly buffer hits_buffer { rt_hit hits[]; };
layout(push_constant) uniform push_block { rt_trace_params params; };

void main()
{
    uint i = gl_GlobalInvocationID.x;
    if (i >= params.ray_count) return;
    rt_ray ray = rays[i];
    rt_hit hit;
    uint tri;
    rt_traverse(ray.org_tmin.xyz, ray.dir_tmax.xyz, ray.org_tmin.w, ray.dir_tmax.w,
                (params.flags & RT_TRACE_ANY_HIT) != 0u, hit, tri);
    hits[i] = hit;
}
