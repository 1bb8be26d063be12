// The raster renderer's split-sum environment light for the glTF material (docs/raster.md): the environment
// prefiltered on the GPU into one lat-long layer per roughness (shaders/ibl_prefilter.comp; C twin ibl_prefilter_d),
// and the DFG table (image/ibl.h, computed on the CPU) uploaded as a texture.
#pragma once
#include "passes/environment.h"

typedef struct gpu_ibl_desc {
    const char *name;
    uint32_t width, height;  // of each prefiltered layer (default 128 x 64)
    uint32_t samples;        // Hammersley points per texel (default 256)
    uint32_t layers;         // default IBL_LAYERS
    const float *roughness;  // per layer; NULL: roughness k / layers for layer k - 1 (roughness 0 is the map itself)
    uint32_t dfg_size;       // nodes per side of the DFG table (default IBL_DFG_SIZE)
    uint32_t dfg_samples;    // points per node (default 1024)
} gpu_ibl_desc;

typedef struct gpu_ibl {
    gpu_image specular;      // RGBA32F 2D array, `layers` layers, lat-long, in the map's frame, radiance unscaled
    gpu_image dfg;           // RGBA32F dfg_size^2: (A, B, C, 0), x = n.v, y = roughness, nodes at the texel centres
    VkSampler sampler;       // bilinear, wrapping in u, clamped in v
    uint32_t layers;
    double prefilter_ms;     // wall time of the prefilter submission
    double dfg_ms;           // CPU time of the DFG table
} gpu_ibl;

bn_result gpu_ibl_create(gpu_context *ctx, const gpu_environment *env, const gpu_ibl_desc *desc, gpu_ibl *out);
void gpu_ibl_destroy(gpu_context *ctx, gpu_ibl *ibl);
