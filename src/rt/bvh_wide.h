// Internal to src/rt: the 4-wide occlusion walk (bvh_wide.c), called by rt_any_hit (bvh_trace.c).
#pragma once
#include "rt/bvh.h"
#include "rt/ray.h"

// Any hit with r->tmin <= t < tmax through bvh->wide; the binary walk's answer for every ray.
bool rt_wide_any_hit_(const rt_bvh *bvh, const rt_ray_pre *r, float tmax);

// bvh_build.c's allocator for large arrays (2 MiB aligned, transparent huge pages; freed with free()): first touches
// of 4 KiB pages are slow on the CI VM. Logs and returns NULL on failure.
void *rt_big_alloc_(size_t count, size_t size, const char *what);
