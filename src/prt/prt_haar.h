// Diffuse transport in Haar wavelets (issue 10; Ng, Ramamoorthi & Hanrahan 2003; docs/wavelets.md): what a Haar bake
// produces and a Haar relighting pass reads.
//
// Per vertex v with normal n, the transport function T_v(w) = V(w) max(0, n.w) (shadowed; unshadowed without V;
// interreflected adds the gathered bounces, RGB) is sampled at the centre w_t of every texel t of a cube of 6 x R x R
// texels, multiplied by the texel's exact solid angle Omega_t (the transport side carries the measure, basis.h's
// BASIS_TRANSPORT role), and Haar-transformed (basis_project). Then, with the lighting's coefficients l (the
// transform of the radiance itself, BASIS_LIGHT role), the exitant radiance's transport part is the dot product
//     sum_i l_i T_v,i  =  sum_t L(w_t) T_v(w_t) Omega_t          (Parseval: exact for the orthonormal Haar basis)
// which is the cube quadrature of int L(w) V(w) max(0, n.w) dw. The diffuse reflectance (albedo / pi) is applied by
// the renderer, as for SH transport (prt.h).
//
// Each row is stored sparse: the smallest coefficients dropped while the dropped energy stays within energy_drop of
// the row's energy (basis_row_sparsify, the energy summed over channels for RGB rows), then optionally quantized to
// 8 or 16 bits with one scale per row and channel (basis_row_quantize's rule). The entries of vertex v are
// [row_start[v], row_start[v + 1]), ascending in coefficient index.
#pragma once
#include <stdbool.h>
#include <stdint.h>

#include "prt/prt.h"

typedef struct prt_haar_settings {
    prt_transport transport;  // PRT_UNSHADOWED, PRT_SHADOWED or PRT_INTERREFLECTED
    int bounces;              // interreflected: 1 .. PRT_MAX_BOUNCES; else 0
    uint32_t cube_size;       // R: a power of two, HAAR_MIN_SIZE .. HAAR_MAX_SIZE (basis/haar.h)
    double energy_drop;       // per-row threshold, in [0, 1); 0 keeps every non-zero coefficient
    int bits;                 // 0 (f32 values), 8 or 16
    float max_edge_m;         // subdivision as prt_settings
    uint32_t max_vertices;
} prt_haar_settings;

typedef struct prt_haar_data {
    prt_haar_settings settings;
    uint64_t scene_hash;
    prt_mesh mesh;
    uint32_t channels;        // 1, or 3 for interreflected
    uint32_t coeff_count;     // 6 R^2
    uint64_t entry_count;     // row_start[vertex_count]
    uint64_t *row_start;      // vertex_count + 1 offsets
    uint32_t *index;          // entry_count coefficient indices, ascending within a row
    float *value;             // entry_count * channels: the coefficient (bits 0) or its dequantized code (bits > 0)
    int16_t *code;            // bits > 0: entry_count * channels codes (value = code * scale / q_max); else NULL
    float *scale;             // bits > 0: vertex_count * channels row scales; else NULL
    double bake_s;            // wall time of the bake (informative)
} prt_haar_data;

// ---- settings, rows, the CPU twin (src/prt/prt_haar.c) -------------------------------------------------------------
// Interreflected transport takes 0 .. PRT_MAX_BOUNCES bounces (default PRT_DEFAULT_BOUNCES); 0 is the shadowed
// transport made by the bounce bake's own rays (tested bit for bit against the shadowed CPU bake). It is baked on the
// CPU (prt_haar_bounce_bake below), RGB rows (3 channels) when bounces > 0.
#define PRT_HAAR_DEFAULT_CUBE_SIZE 32u
#define PRT_HAAR_DEFAULT_ENERGY_DROP 1e-5
void prt_haar_settings_default(prt_haar_settings *s, prt_transport transport);
// One error line naming `what` and the setting, BN_EINPUT, when a value is out of range or not supported.
bn_result prt_haar_settings_check(const prt_haar_settings *s, const char *what);
void prt_haar_data_free(prt_haar_data *d);
// Stored bytes of vertex v's row: per entry a 32-bit index and a 4-byte float (bits 0) or a bits/8-byte code, plus
// 4 bytes of scale per channel when quantized (the cache stores exactly this); and the mean over all vertices.
uint64_t prt_haar_row_bytes(const prt_haar_data *d, uint32_t v);
double prt_haar_bytes_per_vertex(const prt_haar_data *d);

// The texel table both bakes use: per texel t of the 6 R^2 cube texels, (w_t as floats, Omega_t as float) where
// w_t is basis_texel_dir (the texel centre) and Omega_t basis_texel_sr; 4 floats per texel.
bn_result prt_haar_texel_table(uint32_t cube_size, float **out);
// The CPU twin of the GPU bake for one vertex: field[t] = V(w_t) max(0, n.w_t) in double (w_t of basis_texel_dir,
// without the solid angle: basis_project's BASIS_TRANSPORT role applies Omega_t in double), V by an any-hit ray of the
// C BVH from rt_offset_ray(p, n) along the float w_t of the table, as the GPU (shadowed only; bvh may be NULL for
// unshadowed). field: 6 R^2 doubles.
struct rt_bvh;
struct basis;
void prt_haar_cpu_field(const prt_mesh *m, const struct rt_bvh *bvh, const struct basis *b, prt_transport transport,
                        const float *table, uint32_t vertex, double *field);
// Row assembly shared by both bakes: d->settings and d->mesh set, then prt_haar_rows_begin allocates row_start (and
// scale when quantized); prt_haar_rows_add appends vertex v's row (v = 0, 1, ... in order) from its field: the Haar
// transform (basis_project, BASIS_TRANSPORT), basis_row_sparsify(energy_drop), basis_row_quantize(bits).
// scratch: 6 R^2 doubles.
bn_result prt_haar_rows_begin(prt_haar_data *d);
bn_result prt_haar_rows_add(prt_haar_data *d, const struct basis *b, uint32_t v, const double *field, bool with_sr,
                            double *scratch);
// The same from vertex v's row already transformed (6 R^2 coefficients: the GPU transform's, passes/prt_haar_transform.h):
// basis_row_sparsify(energy_drop), basis_row_quantize(bits). prt_haar_rows_add is the projection, then this.
bn_result prt_haar_rows_add_coeffs(prt_haar_data *d, uint32_t v, const double *coeffs);
// RGB rows (d->channels = 3): vertex v's row from three planar fields (field + c 6R^2, each without the solid
// angle: BASIS_TRANSPORT applies it), thresholded on the energy summed over the channels (basis_row_sparsify of the
// per-coefficient RGB norm: one index set for the three channels), each channel quantized with its own scale.
// scratch: 4 x 6 R^2 doubles.
bn_result prt_haar_rows_add_rgb(prt_haar_data *d, const struct basis *b, uint32_t v, const double *field, double *scratch);
// The same from the three channels already transformed (coef: 3 planar x 6 R^2 coefficients); mag: 6 R^2 doubles.
bn_result prt_haar_rows_add_rgb_coeffs(prt_haar_data *d, uint32_t v, const double *coef, double *mag);
// Channels of a bake's rows: 3 when interreflection colours them (bounces > 0), else 1 (as prt_channels).
static inline uint32_t prt_haar_channels(const prt_haar_settings *s) { return s->transport == PRT_INTERREFLECTED && s->bounces > 0 ? 3u : 1u; }
// The whole CPU bake of d->mesh (2 threads for the fields), rows as the GPU bake makes them; interreflected transport
// goes to prt_haar_bounce_bake.
bn_result prt_haar_cpu_bake(prt_haar_data *d, const prt_haar_settings *s);

// ---- interreflection (src/prt/prt_haar_bounce.c; docs/wavelets.md "Interreflection") --------------------------------
// In the texel domain, before the Haar transform, mirroring the SH bake (prt.h "interreflected"): with g(v, t) the
// transport of vertex v towards cube texel t without the solid angle, a_h the albedo interpolated at a hit,
//     g_0(v, t)     = V(w_t) max(0, n_v.w_t)                                            (the shadowed field)
//     g_{b+1}(v, t) = g_0(v, t) + (1/pi) sum_{j: ray w_j hits a front face at h} max(0, n_v.w_j) Omega_j a_h g_b(h, t)
// per colour, g_b(h, .) interpolated with the hit's barycentrics; the bake's result is g_B (= sum of bounces 0..B).
// The hits of one vertex are folded into a sparse gather matrix G (vertex -> mesh vertex, an RGB weight
// (1/pi) cos Omega a_h b_i per entry), made once from one closest-hit ray per texel and reused by every bounce.
// Runs on the CPU, 2 threads. Memory: the fields (g_0 in double, two RGB float fields) take
// PRT_HAAR_BOUNCE_FIELD_BYTES per vertex and texel; a bake over PRT_HAAR_BOUNCE_BUDGET_BYTES is refused.
#define PRT_HAAR_BOUNCE_FIELD_BYTES 32u
#define PRT_HAAR_BOUNCE_BUDGET_BYTES (2ull << 30)
// Bytes of the fields for V vertices at cube size R, and the largest R whose fields fit the budget (0: none).
uint64_t prt_haar_bounce_bytes(uint32_t vertices, uint32_t cube_size);
uint32_t prt_haar_bounce_max_size(uint32_t vertices);
typedef struct prt_haar_bounce_stats {
    double trace_s, gather_s, rows_s; // the rays and G, the B bounce passes, the transform and rows
    double transform_s;               // with a transform hook: its calls (part of rows_s)
    uint64_t rays, hits;              // closest-hit rays (texels with n.w_t > 0), front-face hits among them
    uint64_t gather_entries;          // entries of G
} prt_haar_bounce_stats;
// The interreflected bake's progress, on both twins: one progress line with an ETA (core/util.h) per step, the rays
// ("haar interreflection rays", "... rays (GPU)"), then the bounces: one step per pass on the C twin ("haar
// interreflection bounce k/B"), one for all B passes on the GPU ("haar interreflection bounces B (GPU)"), which runs
// them texel chunk by texel chunk. The fraction is the vertices traced or gathered (C: job 0's share, whose vertices
// cost as much as the other half's on average), on the GPU the passes' work done: chunks weighed by their texels,
// each pass in slices of the vertices (passes/prt_haar_bounce_gpu.h).
typedef struct prt_haar_bounce_report {
    bool quiet; // no progress lines (on_progress is still called)
    // Not NULL: each step's name (as its line says it) and fraction done: 0 when it starts, after each batch, vertex
    // or texel chunk, 1 when it ends; from one thread at a time (the C twin's job 0, else the caller).
    void (*on_progress)(void *user, const char *step, double fraction);
    void *user;
    double (*clock)(void *user); // the lines' clock (NULL: time_now_s; progress_begin_clock): tests replay time
    void *clock_user;
} prt_haar_bounce_report;
typedef struct prt_haar_step prt_haar_step; // one step's progress (prt_haar_bounce.c)
void prt_haar_step_update(prt_haar_step *step, double fraction);
// The interreflected bake of d->mesh (settings s, transport PRT_INTERREFLECTED): d's rows. BN_EINPUT with one line
// when the fields would exceed the budget (naming the largest R that fits). stats may be NULL. Progress lines as
// report says (NULL: the lines, no hook).
bn_result prt_haar_bounce_bake(prt_haar_data *d, const prt_haar_settings *s, const prt_haar_bounce_report *report,
                               prt_haar_bounce_stats *stats);
// The same bake with its two heavy steps done elsewhere (the GPU pass, passes/prt_haar_bounce_gpu.h), each the twin
// of the C step it replaces; the rest (G folded from the hits in double, the rows) is this file's, shared by both.
struct rt_hit;
// A ray is needed where n.w_t > 0 in double (w_t of basis_texel_dir); the float dot of the table's w_t is within
// ~4e-7 of it, so a tracer that traces every texel with float n.w_t > -PRT_HAAR_TRACE_SLACK (shaders/shared.h,
// 1e-5) covers every such ray.
typedef struct prt_haar_gather_matrix {
    uint32_t vertex_count, texel_count;
    const double *g0;        // V x N: g_0 (vertex-major)
    const uint64_t *start;   // V + 1: vertex v's entries are [start[v], start[v + 1]), ascending in u
    const uint32_t *u;       // per entry: the mesh vertex gathered from
    const float *w;          // per entry: its RGB weight (1/pi) sum cos Omega a_h b_i
} prt_haar_gather_matrix;
typedef struct prt_haar_bounce_hooks {
    // Not NULL: the closest-hit rays of vertices [first, first + count) (count <= batch): rec gets one rt_hit per
    // vertex and texel, vertex-major (prim RT_NO_HIT for a miss, else the mesh triangle and the hit's u, v), from
    // rt_offset_ray(p, n) along the table's float w_t (as the C rays), for every texel with float
    // n.w_t > -PRT_HAAR_TRACE_SLACK (the others are not read).
    bn_result (*trace)(void *user, uint32_t first, uint32_t count, struct rt_hit *rec);
    uint32_t batch;
    // Not NULL: g_B = g_0 + G g_{B-1}, g_0 in every channel before the first bounce, into out (V x 3 x N floats,
    // vertex-major, 3 planar channels), summing in float in the C twin's order (entries ascending, zero weights skipped);
    // its progress into step (prt_haar_step_update: the fraction of the texels done).
    bn_result (*gather)(void *user, const prt_haar_gather_matrix *g, int bounces, float *out, prt_haar_step *step);
    void *user;
    prt_haar_bounce_report report; // the progress of both steps, whoever runs them
    // Not NULL: the rows' Haar transform done elsewhere (passes/prt_haar_transform.h on the GPU): count <= transform_batch
    // fields of 6 R^2 floats (g_B of a vertex's channel, or g_0, times Omega_t and rounded to float: vertex-major,
    // planar channels) into as many coefficient vectors. Else basis_project in double (the twin).
    bn_result (*transform)(void *user, const float *fields, uint32_t count, float *coeffs);
    uint32_t transform_batch;
} prt_haar_bounce_hooks;
bn_result prt_haar_bounce_bake_with(prt_haar_data *d, const prt_haar_settings *s, const prt_haar_bounce_hooks *hooks,
                                    prt_haar_bounce_stats *stats);

// ---- the cache file (src/prt/prt_haar_cache.c; docs/wavelets.md "Cache format") ----------------------------------
// Versioned little-endian binary, own magic ("BNHAAR"), a 256-byte header with every setting (transport, bounces,
// R, energy_drop, bits, max edge, vertex budget), a CRC-32 of the header and one of the data; the mesh and the rows
// as stored in prt_haar_data. Written through a temporary file renamed into place. Statuses and `why` as the SH
// cache's (prt.h prt_cache_status): MISSING, CORRUPT (not a Haar cache, truncated, wrong version, checksum, bad
// content), STALE (another scene or other settings); nothing is logged by the reader.
#define PRT_HAAR_CACHE_VERSION 1u
#define PRT_HAAR_CACHE_HEADER_BYTES 256u
#define PRT_HAAR_CACHE_OFFSET_DATA_CRC 120u
bn_result prt_haar_cache_write(const char *path, const prt_haar_data *d, bool overwrite);
prt_cache_status prt_haar_cache_read(const char *path, const scene *s, const prt_haar_settings *want, prt_haar_data *out,
                                     char *why, size_t why_cap);
prt_cache_status prt_haar_cache_validate(const uint8_t *bytes, size_t size, char *why, size_t why_cap);
// <cache folder of prt_cache_default_path>/<scene hash>-haar-<transport>-<settings key>.prth; false without a folder.
bool prt_haar_cache_default_path(const scene *s, const prt_haar_settings *st, char *out, size_t cap);
