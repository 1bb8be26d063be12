// What the PRT accuracy suites share (suite_haar_accuracy.c defines it; suite_bases_prt.c uses it): the bed of one
// scene and map with its path-traced reference, the timing of repeated frames and the error of one frame.
#pragma once
#include "harness.h"
#include "passes/camera.h"
#include "passes/environment.h"
#include "passes/gpu_scene.h"
#include "scene/scene.h"

typedef struct acc_bed {
    gpu_scene gs;
    gpu_environment env;
    render_camera cam;
    image ref;      // the reference's pixel mean
    float *var;     // its variance (3 floats per pixel)
    uint8_t *mask;  // pixels that see geometry
} acc_bed;

typedef struct acc_point {
    const char *method, *rule; // "sh" / "haar"; the Haar rule or NULL
    int order;                 // SH
    uint32_t terms;            // lighting terms: order^2 or K
    uint32_t cube;             // Haar: R
    double bytes;              // transport bytes per vertex
    double ms, redo_ms;        // medians (NAN: none)
    double e, sigma;           // NAN e: no image
} acc_point;

// Median wall ms of b->frames submits after b->warmup; each calls rec. NAN when a submit failed.
typedef void (*acc_rec_fn)(bench *b, VkCommandBuffer cmd, void *r, acc_bed *bed, bool redo);
double acc_time(bench *b, acc_rec_fn rec, void *r, acc_bed *bed, bool redo);
// p->e and p->sigma of the frame in hdr against bed's reference (metrics_rel_rms_denoised); NAN when unreadable.
void acc_error(const acc_bed *bed, gpu_image *hdr, bench *b, acc_point *p);
// The reference (path tracer, --bounces 0, spp samples, its variance) and the mask of pixels that see geometry.
bn_result acc_reference(bench *b, const scene *s, const image *env_img, uint32_t spp, acc_bed *bed);
