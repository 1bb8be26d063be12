// BVH construction: top-down binned SAH (Wald 2007, "On fast Construction of SAH-based Bounding Volume
// Hierarchies", IEEE RT'07), then flattening into the rt_node/rt_tri layout of shaders/shared.h.
//
// Surface area heuristic (Goldsmith & Salmon 1987; MacDonald & Booth 1990): for a random ray that hits a node
// of surface area A, the probability of hitting a child of area A_c is A_c / A, so the expected cost of
// splitting n triangles into (L, R) is  C_node + C_tri (A_L n_L + A_R n_R) / A  against  C_tri n  for a leaf.
// Each node bins the centroids of its triangles into `bins` equal slots per axis of the centroid bounds,
// evaluates the bins - 1 planes between slots on all three axes with two sweeps, and splits at the cheapest;
// a range of at most max_leaf triangles becomes a leaf when that is cheaper than its best split.
#include "rt/bvh.h"
#include "rt/bvh_wide.h"

#include <float.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>

#include "core/util.h"

#define RT_DEFAULT_BINS 16u
#define RT_MAX_BINS 64u
#define RT_DEFAULT_MAX_LEAF 4u
// Below this many triangles a subtree is not worth a thread.
#define RT_PARALLEL_MIN 16384u

// Boxes are 4 wide so that growing one is a 4-lane min and max, which GCC vectorises (lane 3 is ignored).
typedef struct box4 {
    float lo[4], hi[4];
} box4;

// One triangle's bounds; the array of these is partitioned in place. Lane 3 of lo holds the triangle index's
// bits (a small positive float pattern, never NaN, so min/max over it are harmless).
typedef box4 build_ref;

typedef struct build_node {
    box4 box;
    uint32_t a, b;  // leaf: first ref, count; inner: child node indices
    bool leaf;
} build_node;

typedef struct build_ctx {
    build_ref *refs;
    build_node *nodes;
    atomic_uint node_next;
    uint32_t node_cap;
    uint32_t bins, max_leaf, max_depth;
    float node_cost, tri_cost;
} build_ctx;

typedef struct bin {
    box4 box;
    uint32_t count;
} bin;

// Large arrays are 2 MiB aligned and marked for transparent huge pages where Linux offers them (THP in madvise
// mode): on the CI VM a first touch of a 4 KiB page costs about 15 us, which made page faults a third of a
// 1M-triangle build (250 ms per 64 MiB); with huge pages the same memory costs about 10 ms. Freed with free().
void *rt_big_alloc_(size_t count, size_t size, const char *what)
{
    const size_t huge = (size_t)2 << 20;
    if (size && count > ((size_t)-1 - huge) / size) {
        log_error("%s: size overflows (%zu x %zu bytes)", what, count, size);
        return NULL;
    }
    size_t bytes = count * size;
    if (bytes < 2 * huge) return bn_try_alloc(count, size, what);
    bytes = (bytes + huge - 1) / huge * huge;
    void *p = aligned_alloc(huge, bytes);
    if (!p) {
        log_error("%s: out of memory (%zu bytes)", what, bytes);
        return NULL;
    }
#ifdef MADV_HUGEPAGE
    madvise(p, bytes, MADV_HUGEPAGE); // advice only: failure changes nothing
#endif
    return p;
}

static inline float minf_(float a, float b) { return a < b ? a : b; } // fminf is a libm call
static inline float maxf_(float a, float b) { return a > b ? a : b; }

static inline uint32_t ref_prim(const build_ref *r)
{
    uint32_t p;
    memcpy(&p, &r->lo[3], 4);
    return p;
}

static inline float half_area(const box4 *b)
{
    float dx = b->hi[0] - b->lo[0], dy = b->hi[1] - b->lo[1], dz = b->hi[2] - b->lo[2];
    if (!(dx >= 0 && dy >= 0 && dz >= 0)) return 0.0f; // empty box
    return dx * dy + dy * dz + dz * dx;
}

static inline void box_empty(box4 *b)
{
    for (int k = 0; k < 4; k++) b->lo[k] = FLT_MAX, b->hi[k] = -FLT_MAX;
}

static inline void box_grow(box4 *b, const box4 *p)
{
    for (int k = 0; k < 4; k++) {
        b->lo[k] = minf_(b->lo[k], p->lo[k]);
        b->hi[k] = maxf_(b->hi[k], p->hi[k]);
    }
}

// Centroid bounds are grown with 2 x centroid = lo + hi (the factor cancels in the binning).
static inline void box_grow_centroid(box4 *b, const build_ref *r)
{
    for (int k = 0; k < 4; k++) {
        float c = r->lo[k] + r->hi[k];
        b->lo[k] = minf_(b->lo[k], c);
        b->hi[k] = maxf_(b->hi[k], c);
    }
}

static inline float centroid2(const build_ref *r, int k) { return r->lo[k] + r->hi[k]; }

// Levels of inner nodes a median-split subtree of n triangles needs: h(n) = 0 for n <= L, else 1 + h(ceil(n/2)).
static uint32_t median_height(uint32_t n, uint32_t max_leaf)
{
    uint32_t h = 0;
    while (n > max_leaf) n = (n + 1) / 2, h++;
    return h;
}

// Partitions refs[0..n) so that refs[mid] has the mid-th smallest centroid on axis k (Hoare quickselect).
static void select_median(build_ref *refs, uint32_t n, uint32_t mid, int k)
{
    uint32_t lo = 0, hi = n - 1;
    while (lo < hi) {
        float a = centroid2(&refs[lo], k), b = centroid2(&refs[(lo + hi) / 2], k), c = centroid2(&refs[hi], k);
        float pivot = maxf_(minf_(a, b), minf_(maxf_(a, b), c)); // median of three
        uint32_t i = lo, j = hi;
        while (i <= j) {
            while (centroid2(&refs[i], k) < pivot) i++;
            while (centroid2(&refs[j], k) > pivot) j--;
            if (i <= j) {
                build_ref t = refs[i];
                refs[i] = refs[j], refs[j] = t;
                i++;
                if (j == 0) break;
                j--;
            }
        }
        if (mid <= j) hi = j;
        else if (mid >= i) lo = i;
        else break;
    }
}

// Bounds of a range of references and of their (doubled) centroids, computed by whoever made the range.
typedef struct range_bounds {
    box4 box, cbox;
} range_bounds;

static void range_bounds_of(const build_ref *refs, uint32_t n, range_bounds *rb)
{
    box_empty(&rb->box);
    box_empty(&rb->cbox);
    for (uint32_t i = 0; i < n; i++) {
        box_grow(&rb->box, &refs[i]);
        box_grow_centroid(&rb->cbox, &refs[i]);
    }
}

typedef struct build_task {
    build_ctx *ctx;
    uint32_t node, begin, end, depth, threads;
    range_bounds rb;
} build_task;

static void build_range(build_ctx *ctx, uint32_t node, uint32_t begin, uint32_t end, uint32_t depth, uint32_t threads,
                        const range_bounds *rb);

static void *build_thread(void *arg)
{
    build_task *t = arg;
    build_range(t->ctx, t->node, t->begin, t->end, t->depth, t->threads, &t->rb);
    return NULL;
}

static inline uint32_t bin_of(const build_ref *r, int k, float clo, float scale, uint32_t bins)
{
    uint32_t b = (uint32_t)((centroid2(r, k) - clo) * scale);
    return b < bins ? b : bins - 1;
}

// Builds the subtree of refs[begin..end) (with bounds *rb) into ctx->nodes[node]; node is at `depth` (root 0).
static void build_range(build_ctx *ctx, uint32_t node, uint32_t begin, uint32_t end, uint32_t depth, uint32_t threads,
                        const range_bounds *rb)
{
    build_ref *refs = ctx->refs + begin;
    const uint32_t n = end - begin, L = ctx->max_leaf, B = ctx->bins;
    build_node *bn = &ctx->nodes[node];
    bn->box = rb->box;
    const float *clo = rb->cbox.lo, *chi = rb->cbox.hi;

    // Best binned SAH split over the three axes.
    int best_axis = -1;
    uint32_t best_split = 0;
    float best_cost = FLT_MAX;
    float scale[3];
    bin bins[3][RT_MAX_BINS];
    for (int k = 0; k < 3; k++) {
        float extent = chi[k] - clo[k];
        // (1 - 2^-20) keeps the largest centroid inside the last bin.
        scale[k] = extent > 0.0f ? (float)B * (1.0f - 1.0f / 1048576.0f) / extent : 0.0f;
        for (uint32_t b = 0; b < B; b++) {
            box_empty(&bins[k][b].box);
            bins[k][b].count = 0;
        }
    }
    if (n > 1)
        for (uint32_t i = 0; i < n; i++)
            for (int k = 0; k < 3; k++) { // (an axis without extent puts everything into bin 0)
                bin *b = &bins[k][bin_of(&refs[i], k, clo[k], scale[k], B)];
                box_grow(&b->box, &refs[i]);
                b->count++;
            }
    for (int k = 0; k < 3 && n > 1; k++) {
        if (scale[k] == 0.0f) continue;
        // Right-to-left sweep: area and count of bins [b, B).
        float right_area[RT_MAX_BINS];
        uint32_t right_count[RT_MAX_BINS];
        box4 acc;
        box_empty(&acc);
        uint32_t cnt = 0;
        for (uint32_t b = B - 1; b > 0; b--) {
            box_grow(&acc, &bins[k][b].box);
            cnt += bins[k][b].count;
            right_area[b] = half_area(&acc);
            right_count[b] = cnt;
        }
        box_empty(&acc);
        cnt = 0;
        for (uint32_t b = 1; b < B; b++) { // split between bins b-1 and b
            box_grow(&acc, &bins[k][b - 1].box);
            cnt += bins[k][b - 1].count;
            if (cnt == 0 || right_count[b] == 0) continue;
            float cost = half_area(&acc) * (float)cnt + right_area[b] * (float)right_count[b];
            if (cost < best_cost) best_cost = cost, best_axis = k, best_split = b;
        }
    }

    float area = half_area(&bn->box);
    bool sah_found = best_axis >= 0;
    float split_cost = sah_found ? ctx->node_cost + ctx->tri_cost * (area > 0.0f ? best_cost / area : (float)n) : FLT_MAX;
    if (n <= L && ((float)n * ctx->tri_cost <= split_cost || depth >= ctx->max_depth)) {
        bn->leaf = true, bn->a = begin, bn->b = n;
        return;
    }

    uint32_t mid = 0;
    range_bounds left, right;
    if (sah_found) {
        // Partition by bin (the same arithmetic as the binning, so the counts match), collecting the bounds of
        // both sides on the way.
        box_empty(&left.box), box_empty(&left.cbox), box_empty(&right.box), box_empty(&right.cbox);
        uint32_t i = 0, j = n;
        const int k = best_axis;
        while (i < j) {
            if (bin_of(&refs[i], k, clo[k], scale[k], B) < best_split) {
                box_grow(&left.box, &refs[i]);
                box_grow_centroid(&left.cbox, &refs[i]);
                i++;
            } else {
                j--;
                build_ref t = refs[i];
                refs[i] = refs[j], refs[j] = t;
                box_grow(&right.box, &refs[j]);
                box_grow_centroid(&right.cbox, &refs[j]);
            }
        }
        mid = i;
    }
    // Depth guard: the traversal stack holds RT_STACK_SIZE entries and needs one per level, so every leaf must
    // stay at depth <= max_depth <= RT_STACK_SIZE. If a child of the SAH split could not be finished within that
    // depth even by median splits, split this node at the median instead, which always can: rt_bvh_init checked
    // median_height(n) <= max_depth at the root, and depth + median_height(n) <= max_depth at a node implies the
    // same for both median halves one level down.
    if (!sah_found || depth + 1 + median_height(mid, L) > ctx->max_depth ||
        depth + 1 + median_height(n - mid, L) > ctx->max_depth) {
        int k = 0;
        for (int a = 1; a < 3; a++)
            if (chi[a] - clo[a] > chi[k] - clo[k]) k = a;
        mid = n / 2;
        if (chi[k] > clo[k]) select_median(refs, n, mid, k); // else all centroids coincide: any halves do
        range_bounds_of(refs, mid, &left);
        range_bounds_of(refs + mid, n - mid, &right);
    }

    uint32_t child = atomic_fetch_add(&ctx->node_next, 2u);
    BN_CHECK(child + 2 <= ctx->node_cap);
    bn->leaf = false, bn->a = child, bn->b = child + 1;
    if (threads > 1 && n >= RT_PARALLEL_MIN) {
        pthread_t th;
        build_task t = {ctx, child, begin, begin + mid, depth + 1, threads / 2, left};
        if (pthread_create(&th, NULL, build_thread, &t) == 0) {
            build_range(ctx, child + 1, begin + mid, end, depth + 1, threads - threads / 2, &right);
            pthread_join(th, NULL);
            return;
        }
        // no thread available: carry on serially
    }
    build_range(ctx, child, begin, begin + mid, depth + 1, 1, &left);
    build_range(ctx, child + 1, begin + mid, end, depth + 1, 1, &right);
}

typedef struct flatten_ctx {
    const build_ctx *b;
    rt_bvh *bvh;
    uint32_t next;
    double sah_sum;   // sum of node_cost A(inner) + tri_cost n A(leaf)
    uint32_t leaves, max_depth, max_leaf_tris;
} flatten_ctx;

static void set_child_box(rt_node *n, int c, const float lo[3], const float hi[3])
{
    gvec4 *xy = c == 0 ? &n->c0_xy : &n->c1_xy;
    xy->x = lo[0], xy->y = hi[0], xy->z = lo[1], xy->w = hi[1];
    if (c == 0) n->c01_z.x = lo[2], n->c01_z.y = hi[2];
    else n->c01_z.z = lo[2], n->c01_z.w = hi[2];
}

static uint32_t leaf_ref(uint32_t first, uint32_t count)
{
    return RT_LEAF_BIT | (count << RT_LEAF_COUNT_SHIFT) | first;
}

// Depth-first, parents before children, near (first) child right after its parent.
static uint32_t flatten(flatten_ctx *f, uint32_t bi, uint32_t depth)
{
    const build_node *b = &f->b->nodes[bi];
    float area = half_area(&b->box);
    if (b->leaf) {
        f->sah_sum += (double)f->b->tri_cost * b->b * area;
        f->leaves++;
        if (depth > f->max_depth) f->max_depth = depth;
        if (b->b > f->max_leaf_tris) f->max_leaf_tris = b->b;
        return leaf_ref(b->a, b->b);
    }
    f->sah_sum += (double)f->b->node_cost * area;
    uint32_t idx = f->next++;
    rt_node *n = &f->bvh->nodes[idx];
    memset(n, 0, sizeof *n);
    const build_node *c0 = &f->b->nodes[b->a], *c1 = &f->b->nodes[b->b];
    set_child_box(n, 0, c0->box.lo, c0->box.hi);
    set_child_box(n, 1, c1->box.lo, c1->box.hi);
    uint32_t r0 = flatten(f, b->a, depth + 1);
    uint32_t r1 = flatten(f, b->b, depth + 1);
    n = &f->bvh->nodes[idx];
    n->child.x = r0, n->child.y = r1;
    return idx;
}

// The settings and sizes a build can take; one error line naming the BVH otherwise.
static bn_result check_build(const rt_bvh_desc *desc, uint32_t bins, uint32_t max_leaf, uint32_t threads, uint32_t max_depth)
{
    const char *name = desc->name;
    const uint32_t np = desc->tri_count;
    if (bins < 4 || bins > RT_MAX_BINS || max_leaf > RT_MAX_LEAF || threads > 64 || max_depth > RT_STACK_SIZE) {
        log_error("%s: BVH settings out of range (bins %u: 4..%u, max leaf %u: 1..%u, threads %u: 1..64, max depth %u: "
                  "1..%u)", name, bins, RT_MAX_BINS, max_leaf, RT_MAX_LEAF, threads, max_depth, RT_STACK_SIZE);
        return BN_EINPUT;
    }
    if (np > RT_LEAF_FIRST_MASK + 1u) {
        log_error("%s: %u triangles, more than the BVH layout's limit of %u", name, np, RT_LEAF_FIRST_MASK + 1u);
        return BN_EINPUT;
    }
    if (!desc->indices && (uint64_t)np * 3 > desc->vertex_count) {
        log_error("%s: %u triangles need %llu vertices, only %u given", name, np, (unsigned long long)np * 3,
                  desc->vertex_count);
        return BN_EINPUT;
    }
    if (median_height(np, max_leaf) > max_depth) {
        log_error("%s: %u triangles do not fit a BVH of depth %u with %u per leaf", name, np, max_depth, max_leaf);
        return BN_EINPUT;
    }
    return BN_OK;
}

// The build references (triangle bounds) into refs, tri_of_prim set to RT_NO_HIT. Left out: triangles with a
// non-finite coordinate (their bounds would poison the build) and zero-area ones (cross(v1 - v0, v2 - v0) = 0 in
// float: a point or a segment has no normal to shade with). An index past the vertices: one error line, BN_EINPUT.
static bn_result gather_refs(rt_bvh *bvh, const rt_bvh_desc *desc, build_ref *refs, uint32_t *n_out, uint32_t *skipped_out,
                             uint32_t *degenerate_out)
{
    uint32_t n = 0, skipped = 0, degenerate = 0;
    for (uint32_t p = 0; p < desc->tri_count; p++) {
        uint32_t vi[3] = {3 * p, 3 * p + 1, 3 * p + 2};
        if (desc->indices) {
            for (int c = 0; c < 3; c++) {
                vi[c] = desc->indices[3 * (size_t)p + c];
                if (vi[c] >= desc->vertex_count) {
                    log_error("%s: triangle %u uses vertex %u, but there are only %u vertices", desc->name, p, vi[c],
                              desc->vertex_count);
                    return BN_EINPUT;
                }
            }
        }
        const float *v[3] = {desc->positions + 3 * (size_t)vi[0], desc->positions + 3 * (size_t)vi[1],
                             desc->positions + 3 * (size_t)vi[2]};
        bvh->tri_of_prim[p] = RT_NO_HIT;
        bool finite = true;
        for (int c = 0; c < 3; c++)
            for (int k = 0; k < 3; k++) finite = finite && isfinite(v[c][k]);
        if (!finite) {
            skipped++;
            continue;
        }
        vec3 e1 = v3_sub(v3_load(v[1]), v3_load(v[0])), e2 = v3_sub(v3_load(v[2]), v3_load(v[0]));
        vec3 cr = v3_cross(e1, e2);
        if (cr.x == 0.0f && cr.y == 0.0f && cr.z == 0.0f) {
            degenerate++;
            continue;
        }
        build_ref *r = &refs[n++];
        for (int k = 0; k < 3; k++) {
            r->lo[k] = minf_(minf_(v[0][k], v[1][k]), v[2][k]);
            r->hi[k] = maxf_(maxf_(v[0][k], v[1][k]), v[2][k]);
        }
        memcpy(&r->lo[3], &p, 4);
        r->hi[3] = 0;
    }
    *n_out = n, *skipped_out = skipped, *degenerate_out = degenerate;
    return BN_OK;
}

// The flattened tree of a build of n references into bvh->nodes (flat_nodes of them, allocated). The root of the
// flattened tree is always an inner node: a single-leaf tree (or an empty one) gets a root whose second child is an
// empty leaf.
static void flatten_tree(build_ctx *ctx, rt_bvh *bvh, uint32_t n, bool root_leaf, flatten_ctx *f)
{
    *f = (flatten_ctx){.b = ctx, .bvh = bvh};
    if (!root_leaf) {
        flatten(f, 0, 0);
        return;
    }
    box4 empty;
    box_empty(&empty);
    rt_node *root = &bvh->nodes[0];
    memset(root, 0, sizeof *root);
    f->next = 1;
    if (n) {
        set_child_box(root, 0, ctx->nodes[0].box.lo, ctx->nodes[0].box.hi);
        root->child.x = leaf_ref(0, n);
        float a = half_area(&ctx->nodes[0].box);
        f->sah_sum = ctx->node_cost * a + (double)ctx->tri_cost * n * a;
        f->leaves = 1, f->max_depth = 1, f->max_leaf_tris = n;
    } else {
        set_child_box(root, 0, empty.lo, empty.hi);
        root->child.x = leaf_ref(0, 0);
    }
    set_child_box(root, 1, empty.lo, empty.hi);
    root->child.y = leaf_ref(0, 0);
}

// The triangles in leaf order (the references' order after the build), tri_of_prim, and the bounds.
static void store_triangles(const build_ctx *ctx, rt_bvh *bvh, const rt_bvh_desc *desc, uint32_t n)
{
    memset(bvh->tris, 0, sizeof(rt_tri));
    for (uint32_t i = 0; i < n; i++) {
        uint32_t p = ref_prim(&ctx->refs[i]);
        uint32_t vi[3] = {3 * p, 3 * p + 1, 3 * p + 2};
        if (desc->indices)
            for (int c = 0; c < 3; c++) vi[c] = desc->indices[3 * (size_t)p + c];
        const float *v0 = desc->positions + 3 * (size_t)vi[0], *v1 = desc->positions + 3 * (size_t)vi[1],
                    *v2 = desc->positions + 3 * (size_t)vi[2];
        rt_tri *t = &bvh->tris[i];
        t->v0 = (gvec4){v0[0], v0[1], v0[2], 0};
        t->v1 = (gvec4){v1[0], v1[1], v1[2], 0};
        t->v2x = v2[0], t->v2y = v2[1], t->v2z = v2[2];
        t->prim = p;
        bvh->tri_of_prim[p] = i;
    }
    bvh->tri_count = n;
    box4 empty;
    box_empty(&empty);
    memcpy(bvh->bounds_min, n ? ctx->nodes[0].box.lo : empty.lo, sizeof bvh->bounds_min);
    memcpy(bvh->bounds_max, n ? ctx->nodes[0].box.hi : empty.hi, sizeof bvh->bounds_max);
}

bn_result rt_bvh_init(rt_bvh *bvh, const rt_bvh_desc *desc)
{
    double t0 = time_now_s();
    memset(bvh, 0, sizeof *bvh);
    BN_CHECK(desc && desc->name && (desc->tri_count == 0 || desc->positions));
    const uint32_t np = desc->tri_count;
    uint32_t bins = desc->bins ? desc->bins : RT_DEFAULT_BINS;
    uint32_t max_leaf = desc->max_leaf ? desc->max_leaf : RT_DEFAULT_MAX_LEAF;
    uint32_t threads = desc->threads ? desc->threads : 2;
    uint32_t max_depth = desc->max_depth ? desc->max_depth : RT_STACK_SIZE;
    bn_result res = check_build(desc, bins, max_leaf, threads, max_depth);
    if (res) return res;

    build_ctx ctx = {.bins = bins, .max_leaf = max_leaf, .max_depth = max_depth,
                     .node_cost = desc->node_cost > 0 ? desc->node_cost : 1.0f,
                     .tri_cost = desc->tri_cost > 0 ? desc->tri_cost : 1.0f};
    bvh->prim_count = np;
    bvh->tri_of_prim = rt_big_alloc_(np ? np : 1, sizeof(uint32_t), "BVH triangle map");
    ctx.refs = rt_big_alloc_(np ? np : 1, sizeof(build_ref), "BVH build references");
    if (!bvh->tri_of_prim || !ctx.refs) goto oom;
    uint32_t n, skipped, degenerate;
    if ((res = gather_refs(bvh, desc, ctx.refs, &n, &skipped, &degenerate))) {
        free(ctx.refs);
        rt_bvh_finish(bvh);
        return res;
    }

    // A binary tree with n >= 1 leaves of >= 1 triangle has at most 2n - 1 nodes.
    ctx.node_cap = n ? 2 * n : 1;
    ctx.nodes = rt_big_alloc_(ctx.node_cap, sizeof(build_node), "BVH build nodes");
    bvh->tris = rt_big_alloc_(n ? n : 1, sizeof(rt_tri), "BVH triangles");
    if (!ctx.nodes || !bvh->tris) goto oom;
    atomic_init(&ctx.node_next, 1u);
    uint32_t used_threads = (n >= RT_PARALLEL_MIN) ? threads : 1;
    if (n) {
        range_bounds rb;
        range_bounds_of(ctx.refs, n, &rb);
        build_range(&ctx, 0, 0, n, 0, used_threads, &rb);
    }

    uint32_t build_nodes = atomic_load(&ctx.node_next);
    bool root_leaf = n == 0 || ctx.nodes[0].leaf;
    uint32_t flat_nodes = root_leaf ? 1 : build_nodes / 2;
    bvh->nodes = rt_big_alloc_(flat_nodes, sizeof(rt_node), "BVH nodes");
    if (!bvh->nodes) goto oom;
    flatten_ctx f;
    flatten_tree(&ctx, bvh, n, root_leaf, &f);
    BN_CHECK(f.next == flat_nodes);
    bvh->node_count = flat_nodes;
    store_triangles(&ctx, bvh, desc, n);

    rt_bvh_stats *s = &bvh->stats;
    s->prim_count = np, s->tri_count = n, s->skipped_count = skipped, s->degenerate_count = degenerate;
    s->node_count = flat_nodes, s->leaf_count = f.leaves, s->max_depth = f.max_depth;
    s->max_leaf_tris = f.max_leaf_tris;
    s->avg_leaf_tris = f.leaves ? (double)n / f.leaves : 0.0;
    float root_area = n ? half_area(&ctx.nodes[0].box) : 0.0f;
    s->sah_cost = root_area > 0.0f ? f.sah_sum / root_area : 0.0;
    s->node_bytes = (size_t)flat_nodes * sizeof(rt_node);
    s->tri_bytes = (size_t)(n ? n : 1) * sizeof(rt_tri);
    s->threads = used_threads, s->bins = bins, s->max_leaf = max_leaf;
    free(ctx.refs);
    free(ctx.nodes);
    ctx.refs = NULL, ctx.nodes = NULL;
    if (rt_bvh_wide_build(bvh)) goto oom;
    s->total_bytes = s->node_bytes + s->tri_bytes + (size_t)np * sizeof(uint32_t) + s->wide_bytes;
    s->build_s = time_now_s() - t0;
    return BN_OK;

oom: // big_alloc logged the failure
    free(ctx.refs);
    free(ctx.nodes);
    rt_bvh_finish(bvh);
    return BN_EFAIL;
}

bn_result rt_bvh_init_scene(rt_bvh *bvh, const scene *s, const rt_bvh_desc *desc)
{
    rt_bvh_desc d = desc ? *desc : (rt_bvh_desc){0};
    if (!d.name) d.name = s->name[0] ? s->name : "scene";
    d.positions = s->positions;
    d.vertex_count = s->vertex_count;
    d.indices = s->indices;
    d.tri_count = s->index_count / 3;
    return rt_bvh_init(bvh, &d);
}

void rt_bvh_release_cpu_copies(rt_bvh *bvh)
{
    free(bvh->wide), free(bvh->blocks), free(bvh->tri_of_prim);
    bvh->wide = NULL, bvh->blocks = NULL, bvh->tri_of_prim = NULL;
    bvh->wide_count = bvh->block_count = 0;
}

void rt_bvh_finish(rt_bvh *bvh)
{
    free(bvh->nodes);
    free(bvh->wide);
    free(bvh->blocks);
    free(bvh->tris);
    free(bvh->tri_of_prim);
    memset(bvh, 0, sizeof *bvh);
}

void rt_bvh_stats_log(const rt_bvh *bvh, const char *name)
{
    const rt_bvh_stats *s = &bvh->stats;
    log_info("%s: BVH of %u triangles (%u non-finite and %u zero-area left out): %u nodes, %u leaves (avg %.2f, "
             "max %u), depth %u, SAH %.2f, %.2f MiB (nodes %.2f, triangles %.2f), built in %.1f ms on %u thread%s",
             name, s->tri_count, s->skipped_count, s->degenerate_count, s->node_count, s->leaf_count, s->avg_leaf_tris,
             s->max_leaf_tris, s->max_depth, s->sah_cost, s->total_bytes / 1048576.0, s->node_bytes / 1048576.0,
             s->tri_bytes / 1048576.0, s->build_s * 1e3, s->threads, s->threads == 1 ? "" : "s");
}

void rt_bvh_stats_json(const rt_bvh *bvh, json_writer *j)
{
    const rt_bvh_stats *s = &bvh->stats;
    json_object_begin(j);
    json_kint(j, "prims", s->prim_count);
    json_kint(j, "triangles", s->tri_count);
    json_kint(j, "skipped", s->skipped_count);
    json_kint(j, "degenerate", s->degenerate_count);
    json_kint(j, "nodes", s->node_count);
    json_kint(j, "leaves", s->leaf_count);
    json_kint(j, "max_depth", s->max_depth);
    json_kint(j, "max_leaf_triangles", s->max_leaf_tris);
    json_knumber(j, "avg_leaf_triangles", s->avg_leaf_tris);
    json_knumber(j, "sah_cost", s->sah_cost);
    json_knumber(j, "build_ms", s->build_s * 1e3);
    json_kint(j, "node_bytes", (int64_t)s->node_bytes);
    json_kint(j, "triangle_bytes", (int64_t)s->tri_bytes);
    json_kint(j, "total_bytes", (int64_t)s->total_bytes);
    json_kint(j, "wide_nodes", s->wide_nodes);
    json_kint(j, "wide_bytes", (int64_t)s->wide_bytes);
    json_kint(j, "threads", s->threads);
    json_kint(j, "bins", s->bins);
    json_kint(j, "max_leaf", s->max_leaf);
    json_object_end(j);
}
