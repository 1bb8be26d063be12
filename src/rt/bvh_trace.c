// BVH traversal: the C twin of shaders/rt_bvh.glsl (same loop, same order of tests, same arithmetic).
//
// "While-while" traversal (Aila & Laine 2009) over a reference `ref` and a fixed stack of RT_STACK_SIZE
// references: an inner loop walks inner nodes, testing both child boxes, going on with the nearer child that is
// hit (front to back) and pushing the other, until it reaches a leaf; the leaf's triangles are tested and the
// next reference popped. Closest hit shrinks tmax with every hit, which culls boxes behind it; any hit stops at
// the first hit. The builder keeps every leaf at depth <= RT_STACK_SIZE, and a node at depth d is reached with
// at most d entries on the stack, so the stack never overflows.
#include "rt/ray.h" // first: switches FMA contraction off for this file

#include "rt/bvh.h"
#include "rt/bvh_count.h"
#include "rt/bvh_wide.h"

#include <pthread.h>
#include <stdatomic.h>
#include <string.h>

static inline bool child_box_hit(const rt_ray_pre *r, const rt_node *n, int c, float tmax, float *tnear)
{
    const gvec4 *xy = c == 0 ? &n->c0_xy : &n->c1_xy;
    float lo[3] = {xy->x, xy->z, c == 0 ? n->c01_z.x : n->c01_z.z};
    float hi[3] = {xy->y, xy->w, c == 0 ? n->c01_z.y : n->c01_z.w};
    return rt_box_hit(r, lo, hi, tmax, tnear);
}

// c: the counters of rt_trace_count (bvh_count.h), NULL everywhere else (a constant: inlined, the counting goes).
static inline bool traverse(const rt_bvh *bvh, const rt_ray_pre *r, float tmax, bool any, rt_hit *hit, rt_trace_counts *c)
{
    uint32_t stack[RT_STACK_SIZE];
    uint32_t sp = 0, ref = 0; // node 0, the root, is always an inner node
    hit->t = 0, hit->u = 0, hit->v = 0, hit->prim = RT_NO_HIT;
    uint32_t best_tri = RT_NO_HIT;
    bool done = false;
    for (;;) {
        while ((ref & RT_LEAF_BIT) == 0) {
            const rt_node *n = &bvh->nodes[ref];
            if (c) {
                c->node_visits++;
                if (c->node_touched) c->node_touched[ref] = 1;
            }
            float tn0, tn1;
            bool h0 = child_box_hit(r, n, 0, tmax, &tn0);
            bool h1 = child_box_hit(r, n, 1, tmax, &tn1);
            if (h0 && h1) {
                bool swap = tn1 < tn0;
                stack[sp++] = swap ? n->child.x : n->child.y;
                ref = swap ? n->child.y : n->child.x;
            } else if (h0 || h1) {
                ref = h0 ? n->child.x : n->child.y;
            } else if (sp == 0) {
                done = true;
                break;
            } else {
                ref = stack[--sp];
            }
        }
        if (done) break;
        uint32_t first = ref & RT_LEAF_FIRST_MASK;
        uint32_t end = first + ((ref >> RT_LEAF_COUNT_SHIFT) & RT_LEAF_COUNT_MASK);
        for (uint32_t i = first; i < end; i++) {
            const rt_tri *tr = &bvh->tris[i];
            float t, u, v;
            if (c) {
                c->tri_tests++;
                if (c->tri_touched) c->tri_touched[i] = 1;
            }
            if (rt_tri_hit(r, v3(tr->v0.x, tr->v0.y, tr->v0.z), v3(tr->v1.x, tr->v1.y, tr->v1.z),
                           v3(tr->v2x, tr->v2y, tr->v2z), tmax, &t, &u, &v)) {
                if (c) c->tri_hits++;
                tmax = t;
                hit->t = t, hit->u = u, hit->v = v;
                best_tri = i;
                if (any) {
                    hit->prim = tr->prim;
                    return true;
                }
            }
        }
        if (sp == 0) break;
        ref = stack[--sp];
    }
    if (best_tri == RT_NO_HIT) return false;
    hit->prim = bvh->tris[best_tri].prim;
    return true;
}

bool rt_closest_hit(const rt_bvh *bvh, vec3 org, vec3 dir, float tmin, float tmax, rt_hit *hit)
{
    rt_ray_pre r = rt_ray_prepare(org, dir, tmin);
    return traverse(bvh, &r, tmax, false, hit, NULL);
}

bool rt_any_hit_binary(const rt_bvh *bvh, vec3 org, vec3 dir, float tmin, float tmax)
{
    rt_ray_pre r = rt_ray_prepare(org, dir, tmin);
    rt_hit hit;
    return traverse(bvh, &r, tmax, true, &hit, NULL);
}

bool rt_any_hit(const rt_bvh *bvh, vec3 org, vec3 dir, float tmin, float tmax)
{
    rt_ray_pre r = rt_ray_prepare(org, dir, tmin);
    if (!bvh->wide) { // a BVH that rt_bvh_init did not finish (zeroed): the binary walk knows what to do
        rt_hit hit;
        return traverse(bvh, &r, tmax, true, &hit, NULL);
    }
    return rt_wide_any_hit_(bvh, &r, tmax);
}

bool rt_trace_count(const rt_bvh *bvh, vec3 org, vec3 dir, float tmin, float tmax, bool any, rt_hit *hit, rt_trace_counts *c)
{
    rt_ray_pre r = rt_ray_prepare(org, dir, tmin);
    rt_hit h;
    bool got = traverse(bvh, &r, tmax, any, hit ? hit : &h, c);
    c->rays++;
    c->hits += got;
    return got;
}

vec3 rt_hit_point(const rt_bvh *bvh, const rt_hit *hit)
{
    BN_CHECK(hit->prim < bvh->prim_count && bvh->tri_of_prim[hit->prim] != RT_NO_HIT);
    const rt_tri *t = &bvh->tris[bvh->tri_of_prim[hit->prim]];
    float w = 1.0f - hit->u - hit->v;
    return v3(w * t->v0.x + hit->u * t->v1.x + hit->v * t->v2x, w * t->v0.y + hit->u * t->v1.y + hit->v * t->v2y,
              w * t->v0.z + hit->u * t->v1.z + hit->v * t->v2z);
}

vec3 rt_prim_normal(const rt_bvh *bvh, uint32_t prim)
{
    BN_CHECK(prim < bvh->prim_count && bvh->tri_of_prim[prim] != RT_NO_HIT);
    const rt_tri *t = &bvh->tris[bvh->tri_of_prim[prim]];
    vec3 v0 = v3(t->v0.x, t->v0.y, t->v0.z);
    vec3 e1 = v3_sub(v3(t->v1.x, t->v1.y, t->v1.z), v0), e2 = v3_sub(v3(t->v2x, t->v2y, t->v2z), v0);
    return v3_norm(v3_cross(e1, e2));
}

// ---- batches -------------------------------------------------------------------------------------------------

#define RT_BATCH_CHUNK 1024u

typedef struct batch {
    const rt_bvh *bvh;
    const rt_ray *rays;
    rt_hit *hits;       // rt_trace_rays
    uint8_t *occluded;  // rt_any_hit_rays (hits = NULL)
    uint32_t count, flags;
    atomic_uint next;
} batch;

static void trace_one(const batch *b, uint32_t i)
{
    const rt_ray *ray = &b->rays[i];
    if (b->occluded) {
        b->occluded[i] = rt_any_hit(b->bvh, v3(ray->org_tmin.x, ray->org_tmin.y, ray->org_tmin.z),
                                    v3(ray->dir_tmax.x, ray->dir_tmax.y, ray->dir_tmax.z), ray->org_tmin.w, ray->dir_tmax.w);
        return;
    }
    rt_ray_pre r = rt_ray_prepare(v3(ray->org_tmin.x, ray->org_tmin.y, ray->org_tmin.z),
                                  v3(ray->dir_tmax.x, ray->dir_tmax.y, ray->dir_tmax.z), ray->org_tmin.w);
    traverse(b->bvh, &r, ray->dir_tmax.w, (b->flags & RT_TRACE_ANY_HIT) != 0, &b->hits[i], NULL);
}

static void *batch_worker(void *arg)
{
    batch *b = arg;
    for (;;) {
        uint32_t begin = atomic_fetch_add(&b->next, RT_BATCH_CHUNK);
        if (begin >= b->count) break;
        uint32_t end = b->count - begin > RT_BATCH_CHUNK ? begin + RT_BATCH_CHUNK : b->count;
        for (uint32_t i = begin; i < end; i++) trace_one(b, i);
    }
    return NULL;
}

static void run_batch(batch *b, uint32_t threads)
{
    if (threads == 0) threads = 2;
    if (threads > 64) threads = 64;
    uint32_t count = b->count;
    atomic_init(&b->next, 0u);
    pthread_t th[64];
    uint32_t started = 0;
    if (count > RT_BATCH_CHUNK)
        for (uint32_t t = 1; t < threads; t++) {
            if (pthread_create(&th[started], NULL, batch_worker, b) != 0) break; // fewer threads, same result
            started++;
        }
    batch_worker(b);
    for (uint32_t t = 0; t < started; t++) pthread_join(th[t], NULL);
}

void rt_trace_rays(const rt_bvh *bvh, const rt_ray *rays, uint32_t count, rt_hit *hits, uint32_t flags, uint32_t threads)
{
    batch b = {.bvh = bvh, .rays = rays, .hits = hits, .count = count, .flags = flags};
    run_batch(&b, threads);
}

void rt_any_hit_rays(const rt_bvh *bvh, const rt_ray *rays, uint32_t count, uint8_t *occluded, uint32_t threads)
{
    batch b = {.bvh = bvh, .rays = rays, .occluded = occluded, .count = count};
    run_batch(&b, threads);
}
