// The Vulkan layer: thin free functions over raw handles. It knows nothing of scenes, files or windows.
//
//   context   instance + device (CPU devices such as lavapipe accepted; discrete, then integrated GPUs
//             preferred), validation messenger, pipeline cache, one-shot command buffers
//   resource  buffers, images, samplers, upload/readback, synchronization2 barriers with tracked image state
//   pipeline  compute and dynamic-rendering graphics pipelines from embedded SPIR-V, push descriptors
//   timer     timed scopes (debug label + timestamp pair) read back without stalling; wall time per submit
//   swapchain presentation to a VkSurfaceKHR made by the caller (the window stays outside this layer)
//
// Every object is created from a description struct whose `name` is required and becomes its debug name.
// Errors: VK_CHECK aborts with the call, the result and file:line on what cannot fail on valid use;
// failures that can happen (no device, out of memory, device lost) are logged once and returned as bn_result.
// Vulkan 1.3 is required (dynamic rendering, synchronization2), plus VK_KHR_push_descriptor.
#pragma once
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <vulkan/vulkan.h>

#include "core/log.h"

const char *gpu_result_string(VkResult r);

#define VK_CHECK(call)                                                                         \
    do {                                                                                       \
        VkResult vk_r_ = (call);                                                               \
        if (vk_r_ != VK_SUCCESS) bn_abort(#call, __FILE__, __LINE__, "%s", gpu_result_string(vk_r_)); \
    } while (0)

// ---- context ------------------------------------------------------------------------------------------------

typedef struct gpu_context_desc {
    const char *app_name;
    bool validate;                // VK_LAYER_KHRONOS_validation + a debug-utils messenger (warnings and errors)
    bool sync_validation;         // also synchronization validation (implies validate)
    const char *device;           // NULL/"" = automatic; "N" = index in enumeration order; else a name substring
    const char *const *instance_extensions; // extra instance extensions (e.g. from glfwGetRequiredInstanceExtensions)
    uint32_t instance_extension_count;
    bool present;                 // enable VK_KHR_swapchain on the device
    bool no_pipeline_cache_file;  // keep the pipeline cache in memory only
} gpu_context_desc;

typedef struct gpu_context {
    VkInstance instance;
    VkDebugUtilsMessengerEXT messenger;
    VkPhysicalDevice physical;
    VkDevice device;
    VkQueue queue;
    uint32_t queue_family;
    VkPhysicalDeviceProperties props;
    VkPhysicalDeviceDriverProperties driver;
    VkPhysicalDeviceMemoryProperties memory;
    VkDeviceSize max_allocation;        // maxMemoryAllocationSize (Vulkan 1.1): the largest single allocation
    VkPhysicalDeviceFeatures features;  // the core features that were enabled
    bool shader_float64, shader_int64;
    VkPipelineCache pipeline_cache;
    char pipeline_cache_path[1024];
    struct gpu_pipeline_memo *memo;     // compiled compute pipelines, reused by later creations (pipeline.c)
    uint32_t memo_count, memo_cap;
    VkCommandPool command_pool;         // one-shot command buffers (gpu_cmd_begin)
    bool validation, sync_validation;
    bool timestamps;                    // the queue supports timestamps
    double timestamp_period_ns;
    uint64_t timestamp_mask;
    volatile uint32_t validation_messages; // warnings and errors the validation layer reported
    PFN_vkCmdPushDescriptorSetKHR cmd_push_descriptor_set;
    PFN_vkSetDebugUtilsObjectNameEXT set_object_name;
    PFN_vkCmdBeginDebugUtilsLabelEXT cmd_begin_label;
    PFN_vkCmdEndDebugUtilsLabelEXT cmd_end_label;
} gpu_context;

// Environment: BOUNCE_VALIDATE=1 turns validation on, BOUNCE_VALIDATE=sync adds synchronization validation.
bn_result gpu_context_init(gpu_context *ctx, const gpu_context_desc *desc);
void gpu_context_finish(gpu_context *ctx);
// One line per device: index, name, type, driver, API version (for --list-devices and errors).
void gpu_print_devices(FILE *f);
// "llvmpipe (LLVM 15.0.6, 256 bits) [cpu] Mesa 22.3.6 (LLVM 15.0.6), Vulkan 1.3.230"
void gpu_describe(const gpu_context *ctx, char *out, size_t cap);
const char *gpu_device_type_string(VkPhysicalDeviceType t);
void gpu_set_name(const gpu_context *ctx, VkObjectType type, uint64_t handle, const char *name);
void gpu_wait_idle(gpu_context *ctx);

// One-shot command buffers: begin, record, submit and wait. wall_ms (optional) = submit..fence signalled.
VkCommandBuffer gpu_cmd_begin(gpu_context *ctx, const char *name);
bn_result gpu_cmd_submit_wait(gpu_context *ctx, VkCommandBuffer cmd, double *wall_ms);

// Debug labels (no-ops without debug utils).
void gpu_label_begin(const gpu_context *ctx, VkCommandBuffer cmd, const char *name);
void gpu_label_end(const gpu_context *ctx, VkCommandBuffer cmd);

// ---- resources ----------------------------------------------------------------------------------------------

typedef enum gpu_memory {
    GPU_MEMORY_DEVICE = 0, // device-local (mapped anyway when the device-local type is host-visible, e.g. lavapipe)
    GPU_MEMORY_UPLOAD,     // host-visible, coherent: written by the CPU
    GPU_MEMORY_READBACK,   // host-visible, cached: read by the CPU
} gpu_memory;

typedef struct gpu_buffer_desc {
    const char *name;
    VkDeviceSize size;
    VkBufferUsageFlags usage; // TRANSFER_SRC/DST are always added
    gpu_memory memory;
    const void *data;         // optional: the initial contents, `size` bytes (as sokol's sg_buffer_desc.data)
} gpu_buffer_desc;

typedef struct gpu_buffer {
    VkBuffer buffer;
    VkDeviceMemory memory;
    VkDeviceSize size;
    void *mapped;             // persistent mapping when host-visible, else NULL
    bool coherent;
} gpu_buffer;

bn_result gpu_buffer_create(gpu_context *ctx, const gpu_buffer_desc *desc, gpu_buffer *out);
void gpu_buffer_destroy(gpu_context *ctx, gpu_buffer *buf);
// Copies through the mapping when there is one, else through a staging buffer and a waited submit.
bn_result gpu_buffer_upload(gpu_context *ctx, gpu_buffer *dst, VkDeviceSize offset, const void *data, VkDeviceSize size);
bn_result gpu_buffer_readback(gpu_context *ctx, const gpu_buffer *src, VkDeviceSize offset, void *data, VkDeviceSize size);
// A device-local storage buffer holding `data`: BN_EINPUT (logged, naming the buffer) when it is larger than one
// storage-buffer binding can address (maxStorageBufferRange: 128 MiB on lavapipe), so a too-big scene is refused
// instead of read past the range.
bn_result gpu_storage_buffer_create(gpu_context *ctx, const char *name, const void *data, VkDeviceSize size, gpu_buffer *out);

typedef struct gpu_image_desc {
    const char *name;
    VkFormat format;
    uint32_t width, height;
    uint32_t layers;          // 0 = 1
    VkImageUsageFlags usage;  // TRANSFER_SRC/DST are always added
    bool cube;                // 6 layers viewed as a cube map (view type CUBE)
    bool array;               // view as a 2D array even with one layer (shaders declare sampler2DArray)
    const void *data;         // optional: the initial texels, tightly packed, layer after layer; the image is then
                              // left SHADER_READ_ONLY for fragment and compute shaders (as after gpu_image_upload)
} gpu_image_desc;

typedef struct gpu_image {
    VkImage image;
    VkDeviceMemory memory;
    VkImageView view;         // all layers: 2D, 2D_ARRAY or CUBE
    VkImageView *layer_views; // one 2D view per layer (render targets), or NULL when layers == 1 (use view)
    VkFormat format;
    uint32_t width, height, layers;
    VkImageAspectFlags aspect;
    // State after the last recorded use. Barriers are derived from it, so command buffers must be submitted in
    // the order they were recorded (true for everything in bounce: one queue, record-then-submit).
    VkImageLayout layout;
    VkPipelineStageFlags2 stage;
    VkAccessFlags2 access;
} gpu_image;

bn_result gpu_image_create(gpu_context *ctx, const gpu_image_desc *desc, gpu_image *out);
void gpu_image_destroy(gpu_context *ctx, gpu_image *img);
VkImageView gpu_image_layer_view(const gpu_image *img, uint32_t layer);
uint32_t gpu_format_size(VkFormat format); // bytes per texel of the formats bounce uses
// Tightly packed texels of one layer; leaves the image SHADER_READ_ONLY for fragment and compute shaders.
bn_result gpu_image_upload(gpu_context *ctx, gpu_image *img, uint32_t layer, const void *data, size_t size);
bn_result gpu_image_readback(gpu_context *ctx, gpu_image *img, uint32_t layer, void *data, size_t size);
// Recorded variants (caller submits); the staging buffer must outlive the submission.
void gpu_cmd_copy_image_to_buffer(VkCommandBuffer cmd, gpu_image *img, uint32_t layer, gpu_buffer *dst);

// Synchronization2 barriers. An image's barrier goes from its tracked state to the new one; a transition from
// read to read in the same layout, at stages and accesses the last one covered, is left out (nothing to order).
// A pass gathers its barriers in a gpu_barriers and records them as one vkCmdPipelineBarrier2 (as niagara's
// pipelineBarrier2 takes arrays); the single-barrier functions below are batches of one.
#define GPU_BARRIER_MAX_IMAGES 16
#define GPU_BARRIER_MAX_BUFFERS 8
#define GPU_BARRIER_MAX_MEMORY 4
typedef struct gpu_barriers {
    VkMemoryBarrier2 memory[GPU_BARRIER_MAX_MEMORY];
    VkBufferMemoryBarrier2 buffers[GPU_BARRIER_MAX_BUFFERS];
    VkImageMemoryBarrier2 images[GPU_BARRIER_MAX_IMAGES];
    uint32_t memory_count, buffer_count, image_count;
} gpu_barriers;
void gpu_barriers_image(gpu_barriers *b, gpu_image *img, VkImageLayout layout, VkPipelineStageFlags2 stage, VkAccessFlags2 access);
void gpu_barriers_sampled(gpu_barriers *b, gpu_image *img); // sampled by fragment and compute shaders
void gpu_barriers_storage(gpu_barriers *b, gpu_image *img); // compute read/write
void gpu_barriers_memory(gpu_barriers *b, VkPipelineStageFlags2 src_stage, VkAccessFlags2 src_access,
                         VkPipelineStageFlags2 dst_stage, VkAccessFlags2 dst_access);
void gpu_barriers_buffer(gpu_barriers *b, const gpu_buffer *buf, VkPipelineStageFlags2 src_stage, VkAccessFlags2 src_access,
                         VkPipelineStageFlags2 dst_stage, VkAccessFlags2 dst_access);
// One vkCmdPipelineBarrier2 with everything gathered (none when nothing was), and empties the batch.
void gpu_barriers_record(VkCommandBuffer cmd, gpu_barriers *b);

void gpu_image_barrier(const gpu_context *ctx, VkCommandBuffer cmd, gpu_image *img, VkImageLayout layout,
                       VkPipelineStageFlags2 stage, VkAccessFlags2 access);
void gpu_memory_barrier(VkCommandBuffer cmd, VkPipelineStageFlags2 src_stage, VkAccessFlags2 src_access,
                        VkPipelineStageFlags2 dst_stage, VkAccessFlags2 dst_access);
void gpu_image_to_sampled(const gpu_context *ctx, VkCommandBuffer cmd, gpu_image *img);
void gpu_image_to_storage(const gpu_context *ctx, VkCommandBuffer cmd, gpu_image *img);

// The stage of vkCmdFillBuffer and vkCmdUpdateBuffer. The specification lists both among the clear commands
// (VK_PIPELINE_STAGE_2_CLEAR_BIT); validation layers before 1.3.280 (Debian 12 ships 1.3.239) track them at
// COPY (KhronosGroup/Vulkan-ValidationLayers#7406, #7543), and a barrier naming only one stage then leaves a
// real hazard unreported or a false one reported. Barriers around them name both.
#define GPU_STAGE_BUFFER_WRITE (VK_PIPELINE_STAGE_2_CLEAR_BIT | VK_PIPELINE_STAGE_2_COPY_BIT)
// An inline update of the first `size` bytes (<= 65536; vkCmdUpdateBuffer): ordered after the earlier commands
// whose `readers` stages read the buffer, and made visible to the later ones as `read_access`.
void gpu_cmd_update_buffer(VkCommandBuffer cmd, gpu_buffer *buf, const void *data, VkDeviceSize size,
                           VkPipelineStageFlags2 readers, VkAccessFlags2 read_access);

typedef struct gpu_sampler_desc {
    const char *name;
    VkFilter filter;               // 0 = NEAREST, VK_FILTER_LINEAR
    VkSamplerAddressMode address;  // 0 = REPEAT
    VkSamplerAddressMode address_v; // 0 = same as address
    bool compare;                  // depth comparison (shadow maps, LESS_OR_EQUAL)
} gpu_sampler_desc;
bn_result gpu_sampler_create(gpu_context *ctx, const gpu_sampler_desc *desc, VkSampler *out);
void gpu_sampler_destroy(gpu_context *ctx, VkSampler s);

// ---- pipelines ----------------------------------------------------------------------------------------------

typedef struct gpu_shader {
    const char *name;
    const uint32_t *code;
    size_t size; // bytes
} gpu_shader;

typedef struct gpu_binding {
    uint32_t binding;
    VkDescriptorType type;
} gpu_binding;

#define GPU_MAX_BINDINGS 16
#define GPU_MAX_COLOR 8
#define GPU_MAX_SPEC 16

typedef struct gpu_vertex_attr {
    uint32_t location;
    VkFormat format;
    uint32_t stride;     // each attribute is its own vertex buffer binding (binding = index in the array)
} gpu_vertex_attr;

typedef struct gpu_compute_desc {
    const char *name;
    gpu_shader shader;
    const gpu_binding *bindings;
    uint32_t binding_count;
    uint32_t push_size;
    const uint32_t *spec;  // specialization constants: constant_id i = spec[i]
    uint32_t spec_count;
} gpu_compute_desc;

typedef struct gpu_graphics_desc {
    const char *name;
    gpu_shader vert, frag;             // frag.code == NULL: depth-only
    const gpu_binding *bindings;
    uint32_t binding_count;
    uint32_t push_size;                // visible to both stages
    const uint32_t *spec;
    uint32_t spec_count;
    const gpu_vertex_attr *attrs;      // NULL: no vertex input (vertex pulling or full-screen triangle)
    uint32_t attr_count;
    const VkFormat *color_formats;
    uint32_t color_count;
    VkFormat depth_format;             // VK_FORMAT_UNDEFINED = none
    VkCullModeFlags cull;              // 0 = none
    bool clockwise_front;              // default: counter-clockwise front faces (glTF)
    bool depth_test, depth_write;
    bool depth_bias;                   // dynamic depth bias (vkCmdSetDepthBias)
    bool depth_clamp;
    bool additive_blend;               // ONE + ONE on every colour attachment
} gpu_graphics_desc;

typedef struct gpu_pipeline {
    VkPipeline pipeline;
    VkPipelineLayout layout;
    VkDescriptorSetLayout set_layout;
    VkPipelineBindPoint bind_point;
    VkShaderStageFlags stages;
    uint32_t push_size;
    gpu_binding bindings[GPU_MAX_BINDINGS];
    uint32_t binding_count;
    bool memo;  // owned by the context's memo: gpu_pipeline_destroy leaves the Vulkan objects to gpu_context_finish
} gpu_pipeline;

bn_result gpu_compute_pipeline_create(gpu_context *ctx, const gpu_compute_desc *desc, gpu_pipeline *out);
bn_result gpu_graphics_pipeline_create(gpu_context *ctx, const gpu_graphics_desc *desc, gpu_pipeline *out);
void gpu_pipeline_destroy(gpu_context *ctx, gpu_pipeline *p);
// Destroys the compute pipelines the memo holds (gpu_context_finish calls it).
void gpu_pipeline_memo_finish(gpu_context *ctx);

// A resource for one binding of the bound pipeline; the descriptor type comes from the pipeline.
typedef struct gpu_descriptor {
    uint32_t binding;
    const gpu_buffer *buffer;  // buffers: whole buffer unless range != 0
    VkDeviceSize offset, range;
    const gpu_image *image;    // images: image->view unless view is set; layout = the image's tracked layout
    VkImageView view;
    VkSampler sampler;         // combined image samplers
} gpu_descriptor;

// Binds the pipeline and pushes its descriptors (VK_KHR_push_descriptor: no pools, no lifetimes).
void gpu_bind(const gpu_context *ctx, VkCommandBuffer cmd, const gpu_pipeline *p, const gpu_descriptor *d,
              uint32_t count);
void gpu_push_constants(VkCommandBuffer cmd, const gpu_pipeline *p, const void *data, uint32_t size);
// Dispatch enough groups of `local` invocations to cover n (per axis).
static inline uint32_t gpu_groups(uint32_t n, uint32_t local) { return (n + local - 1) / local; }

// Dynamic rendering into colour targets (+ optional depth). clear: colour cleared to `clear_color` (else
// loaded), depth cleared to 1. Images are transitioned to attachment layouts. layer selects an array layer.
typedef struct gpu_render_desc {
    gpu_image *color[GPU_MAX_COLOR];
    uint32_t color_count;
    gpu_image *depth;
    uint32_t layer;
    bool clear;
    float clear_color[4];
    uint32_t width, height;    // 0 = the first attachment's size
} gpu_render_desc;
void gpu_render_begin(const gpu_context *ctx, VkCommandBuffer cmd, const gpu_render_desc *desc);
void gpu_render_end(VkCommandBuffer cmd);

// ---- timer --------------------------------------------------------------------------------------------------

// A set of named scopes (declared once by the caller, e.g. with an X-macro), timed with a timestamp pair and
// labelled for debuggers. `slots` frames may be in flight: results of a slot are read when it comes round
// again (gpu_timer_frame_begin), never waiting; gpu_timer_collect reads the current slot after its fence.
#define GPU_TIMER_MAX_SCOPES 32
#define GPU_TIMER_MAX_SLOTS 4
typedef struct gpu_timer_desc {
    const char *name;
    const char *const *scope_names;
    uint32_t scope_count;
    uint32_t slots;            // 0 = 1
} gpu_timer_desc;

typedef struct gpu_timer {
    VkQueryPool pool;
    const char *const *names;
    uint32_t scope_count, slots, slot;
    bool written[GPU_TIMER_MAX_SLOTS][GPU_TIMER_MAX_SCOPES];
    bool recorded[GPU_TIMER_MAX_SLOTS];
    double ms[GPU_TIMER_MAX_SCOPES];     // latest result per scope (NaN until one arrives)
    bool enabled;
} gpu_timer;

bn_result gpu_timer_create(gpu_context *ctx, const gpu_timer_desc *desc, gpu_timer *out);
void gpu_timer_destroy(gpu_context *ctx, gpu_timer *t);
void gpu_timer_frame_begin(gpu_context *ctx, gpu_timer *t, VkCommandBuffer cmd); // next slot: read old, reset
void gpu_timer_begin(const gpu_context *ctx, gpu_timer *t, VkCommandBuffer cmd, uint32_t scope);
void gpu_timer_end(const gpu_context *ctx, gpu_timer *t, VkCommandBuffer cmd, uint32_t scope);
void gpu_timer_collect(gpu_context *ctx, gpu_timer *t); // after the current slot's submission completed
static inline double gpu_timer_ms(const gpu_timer *t, uint32_t scope) { return t->ms[scope]; }

// ---- swapchain ----------------------------------------------------------------------------------------------

#define GPU_SWAPCHAIN_MAX_IMAGES 8
#define GPU_FRAMES_IN_FLIGHT 2
typedef struct gpu_swapchain {
    VkSurfaceKHR surface;      // owned by the caller
    VkSwapchainKHR swapchain;
    VkFormat format;
    VkExtent2D extent;
    uint32_t image_count;
    gpu_image images[GPU_SWAPCHAIN_MAX_IMAGES]; // memory-less wrappers for barriers
    VkSemaphore acquired[GPU_FRAMES_IN_FLIGHT];
    VkSemaphore rendered[GPU_SWAPCHAIN_MAX_IMAGES];
    VkFence fences[GPU_FRAMES_IN_FLIGHT];
    VkCommandPool pool;
    VkCommandBuffer cmd[GPU_FRAMES_IN_FLIGHT];
    uint32_t frame;            // frame counter; frame % GPU_FRAMES_IN_FLIGHT is the slot
    uint32_t image_index;
    double last_wait_ms;       // CPU time blocked on the slot's fence
} gpu_swapchain;

bn_result gpu_swapchain_create(gpu_context *ctx, VkSurfaceKHR surface, uint32_t width, uint32_t height,
                               gpu_swapchain *out);
void gpu_swapchain_destroy(gpu_context *ctx, gpu_swapchain *sc);
// Waits for the slot, acquires an image and begins the slot's command buffer. Returns NULL when the swapchain
// is out of date (call gpu_swapchain_resize) or the window has zero size.
VkCommandBuffer gpu_swapchain_frame_begin(gpu_context *ctx, gpu_swapchain *sc);
// Transitions the acquired image to PRESENT, submits and presents. Returns false when out of date.
bool gpu_swapchain_frame_end(gpu_context *ctx, gpu_swapchain *sc, VkCommandBuffer cmd);
bn_result gpu_swapchain_resize(gpu_context *ctx, gpu_swapchain *sc, uint32_t width, uint32_t height);
static inline gpu_image *gpu_swapchain_image(gpu_swapchain *sc) { return &sc->images[sc->image_index]; }
