// The 4-wide BVH of the CPU occlusion query (rt_any_hit): the binary BVH collapsed to nodes of up to four children,
// whose four boxes are tested at once (SSE on x86-64, the same arithmetic in scalar C elsewhere), and whose leaf
// children's triangles are tested four at a time (rt_tri4 blocks, rt_tri_hit's arithmetic). CPU only: the GPU
// traverses the binary layout (shaders/rt_bvh.glsl), and rt_closest_hit and rt_trace_rays stay on the binary walk
// they mirror.
//
// Why the answer is the binary walk's, bit for bit. A wide node's child boxes are boxes of the binary tree (the
// collapse only skips inner levels), leaves are the binary leaves, and triangles go through the same rt_tri_hit.
// A box's slab distances (b - o) * (1/d) are monotone in b under round-to-nearest, so a parent box (the exact
// float min/max of its children) gives an interval [tnear, tfar] that contains each child's: whenever a box passes
// the test, so do all of its ancestors, in the binary tree and in the wide one. With tmax fixed (an occlusion query
// does not shrink it), both walks therefore reach exactly the leaves whose own box passes, and "some triangle of
// those leaves is hit in [tmin, tmax)" is the same statement for both (each triangle gets rt_tri_hit's decision,
// lane by lane): only the order (which hit is found first, how much work it takes) differs. docs/rt.md "4-wide
// occlusion".
#include "rt/ray.h" // first: switches FMA contraction off for this file

#include "rt/bvh_wide.h"

#include <stdlib.h>
#include <string.h>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "core/util.h"

// ---- collapse ------------------------------------------------------------------------------------------------

typedef struct wide_child {
    uint32_t ref; // binary reference: inner node index or leaf
    float lo[3], hi[3];
} wide_child;

static float child_half_area(const wide_child *c)
{
    float dx = c->hi[0] - c->lo[0], dy = c->hi[1] - c->lo[1], dz = c->hi[2] - c->lo[2];
    return dx * dy + dy * dz + dz * dx;
}

static void binary_child(const rt_node *n, int c, wide_child *out)
{
    const gvec4 *xy = c == 0 ? &n->c0_xy : &n->c1_xy;
    out->ref = c == 0 ? n->child.x : n->child.y;
    out->lo[0] = xy->x, out->hi[0] = xy->y, out->lo[1] = xy->z, out->hi[1] = xy->w;
    out->lo[2] = c == 0 ? n->c01_z.x : n->c01_z.z;
    out->hi[2] = c == 0 ? n->c01_z.y : n->c01_z.w;
}

typedef struct collapse_ctx {
    const rt_bvh *bvh;
    rt_node4 *nodes;
    uint32_t next;
} collapse_ctx;

// The wide node for binary inner node `bi`: its two children, then repeatedly the inner child of largest surface
// area opened into its own two (the usual SAH-minded collapse, e.g. Wald et al. 2008, "Getting rid of packets"),
// until four or only leaves remain. Empty leaves are dropped: they hold nothing to hit.
static uint32_t collapse(collapse_ctx *c, uint32_t bi)
{
    wide_child ch[4];
    int k = 2;
    binary_child(&c->bvh->nodes[bi], 0, &ch[0]);
    binary_child(&c->bvh->nodes[bi], 1, &ch[1]);
    while (k < 4) {
        int best = -1;
        float best_area = -1.0f;
        for (int i = 0; i < k; i++)
            if (!(ch[i].ref & RT_LEAF_BIT) && child_half_area(&ch[i]) > best_area) best = i, best_area = child_half_area(&ch[i]);
        if (best < 0) break;
        const rt_node *n = &c->bvh->nodes[ch[best].ref];
        binary_child(n, 0, &ch[best]);
        binary_child(n, 1, &ch[k++]);
    }
    uint32_t idx = c->next++;
    rt_node4 *w = &c->nodes[idx];
    memset(w, 0, sizeof *w);
    for (int a = 0; a < 3; a++) // unused slots: an empty box, which every ray misses (see wide_boxes)
        for (int i = 0; i < 4; i++) w->lo[a][i] = INFINITY, w->hi[a][i] = -INFINITY;
    uint32_t used = 0;
    for (int i = 0; i < k; i++) {
        bool leaf = (ch[i].ref & RT_LEAF_BIT) != 0;
        if (leaf && ((ch[i].ref >> RT_LEAF_COUNT_SHIFT) & RT_LEAF_COUNT_MASK) == 0) continue;
        for (int a = 0; a < 3; a++) w->lo[a][used] = ch[i].lo[a], w->hi[a][used] = ch[i].hi[a];
        w->child[used++] = ch[i].ref; // inner children get their wide index below
    }
    w->count = used;
    for (uint32_t i = 0; i < used; i++) w->leaf_mask |= (uint32_t)((w->child[i] & RT_LEAF_BIT) != 0) << i;
    for (uint32_t i = 0; i < used; i++) {
        uint32_t ref = c->nodes[idx].child[i];
        if (!(ref & RT_LEAF_BIT)) {
            uint32_t sub = collapse(c, ref);
            c->nodes[idx].child[i] = sub;
        }
    }
    return idx;
}

// The leaf triangles of every wide node into bvh->blocks (node.block_first, block_count). A node's leaf children
// hold at most 4 * RT_MAX_LEAF triangles, so sum ceil(n / 4) <= tri_count / 4 + wide_count bounds the blocks.
static bn_result make_blocks(rt_bvh *bvh)
{
    size_t cap = (size_t)bvh->tri_count / 4 + bvh->wide_count + 1;
    bvh->blocks = rt_big_alloc_(cap, sizeof(rt_tri4), "BVH4 triangle blocks"); // pages past the last block stay untouched
    if (!bvh->blocks) return BN_EFAIL;
    uint32_t nb = 0;
    for (uint32_t w = 0; w < bvh->wide_count; w++) {
        rt_node4 *n = &bvh->wide[w];
        n->block_first = nb;
        uint32_t lane = 4;
        for (uint32_t slot = 0; slot < n->count; slot++) {
            if (!(n->leaf_mask >> slot & 1u)) continue;
            uint32_t first = n->child[slot] & RT_LEAF_FIRST_MASK;
            uint32_t end = first + ((n->child[slot] >> RT_LEAF_COUNT_SHIFT) & RT_LEAF_COUNT_MASK);
            for (uint32_t i = first; i < end; i++, lane++) {
                if (lane == 4) memset(&bvh->blocks[nb++], 0, sizeof(rt_tri4)), lane = 0;
                rt_tri4 *b = &bvh->blocks[nb - 1];
                const rt_tri *t = &bvh->tris[i];
                const float v[3][3] = {{t->v0.x, t->v0.y, t->v0.z}, {t->v1.x, t->v1.y, t->v1.z}, {t->v2x, t->v2y, t->v2z}};
                for (int k = 0; k < 3; k++)
                    for (int a = 0; a < 3; a++) b->v[k][a][lane] = v[k][a];
                b->tri[lane] = i, b->lane_bit[lane] = 1u << slot, b->bits |= 1u << slot;
            }
        }
        n->block_count = nb - n->block_first;
    }
    BN_CHECK(nb <= cap);
    bvh->block_count = nb;
    return BN_OK;
}

bn_result rt_bvh_wide_build(rt_bvh *bvh)
{
    // Every wide node takes at least one binary inner node (its own), so node_count bounds the count; the array
    // has that size, of which only the pages of the nodes made are ever touched.
    bvh->wide = rt_big_alloc_(bvh->node_count, sizeof(rt_node4), "BVH4 nodes");
    if (!bvh->wide) return BN_EFAIL;
    collapse_ctx c = {.bvh = bvh, .nodes = bvh->wide};
    collapse(&c, 0);
    size_t bytes = (size_t)c.next * sizeof(rt_node4);
    bvh->wide_count = c.next;
    if (make_blocks(bvh)) return BN_EFAIL; // rt_bvh_finish frees what was made
    bvh->stats.wide_nodes = c.next;
    bvh->stats.wide_bytes = bytes + (size_t)bvh->block_count * sizeof(rt_tri4);
    return BN_OK;
}

// ---- occlusion -----------------------------------------------------------------------------------------------

// rt_tri_hit on leaf-order triangle i.
static inline bool tri_of_hit(const rt_bvh *bvh, const rt_ray_pre *r, uint32_t i, float tmax)
{
    const rt_tri *tr = &bvh->tris[i];
    float t, u, v;
    return rt_tri_hit(r, v3(tr->v0.x, tr->v0.y, tr->v0.z), v3(tr->v1.x, tr->v1.y, tr->v1.z), v3(tr->v2x, tr->v2y, tr->v2z), tmax, &t, &u,
                      &v);
}

// One wide node's four slab tests: rt_box_hit's arithmetic lane by lane, with the planes ordered by the sign of
// 1/d once per ray instead of a min and a max per axis. The distances t0 = (lo - o_lo) / d and t1 = (hi - o_hi) / d of
// rt_box_hit satisfy t0 <= t1 when 1/d > 0 (lo <= hi, o_lo >= o_hi, and rounding is monotone) and t0 >= t1 when
// 1/d < 0 (then o_lo = o_hi: a parallel slab always has 1/d = +1e30), so min(t0, t1) and max(t0, t1) are the
// near and far distance taken here, equal in value (a zero may differ in sign, which no comparison sees); what
// follows is rt_box_hit's (minps/maxps are rt_minf/rt_maxf: (a < b) ? a : b and (a > b) ? a : b). Unused slots
// hold lo = +inf, hi = -inf: the near distance is +inf and the far one -inf on every axis (1/d is finite and
// nonzero), so they never pass. Returns the mask of the children hit.
#if defined(__SSE2__)
typedef struct wide_ray {
    const rt_ray_pre *r;
    float tmax;
    int near[3], far[3]; // float offsets of the near and far planes of axis a in a node: lo[a] or hi[a]
    __m128 onear[3], ofar[3], inv[3], vtmin, vtmax;
} wide_ray;

static inline void wide_ray_init(wide_ray *w, const rt_ray_pre *r, float tmax)
{
    w->r = r, w->tmax = tmax;
    for (int a = 0; a < 3; a++) {
        bool pos = r->inv_dir[a] >= 0.0f;
        w->near[a] = pos ? 4 * a : 12 + 4 * a, w->far[a] = pos ? 12 + 4 * a : 4 * a;
        w->onear[a] = _mm_set1_ps(pos ? r->box_org_lo[a] : r->box_org_hi[a]);
        w->ofar[a] = _mm_set1_ps(pos ? r->box_org_hi[a] : r->box_org_lo[a]);
        w->inv[a] = _mm_set1_ps(r->inv_dir[a]);
    }
    w->vtmin = _mm_set1_ps(r->tmin), w->vtmax = _mm_set1_ps(tmax);
}

static inline uint32_t wide_boxes(const wide_ray *w, const rt_node4 *n)
{
    const float *p = n->lo[0]; // lo[3][4] then hi[3][4]
    __m128 nx = _mm_mul_ps(_mm_sub_ps(_mm_load_ps(p + w->near[0]), w->onear[0]), w->inv[0]);
    __m128 fx = _mm_mul_ps(_mm_sub_ps(_mm_load_ps(p + w->far[0]), w->ofar[0]), w->inv[0]);
    __m128 ny = _mm_mul_ps(_mm_sub_ps(_mm_load_ps(p + w->near[1]), w->onear[1]), w->inv[1]);
    __m128 fy = _mm_mul_ps(_mm_sub_ps(_mm_load_ps(p + w->far[1]), w->ofar[1]), w->inv[1]);
    __m128 nz = _mm_mul_ps(_mm_sub_ps(_mm_load_ps(p + w->near[2]), w->onear[2]), w->inv[2]);
    __m128 fz = _mm_mul_ps(_mm_sub_ps(_mm_load_ps(p + w->far[2]), w->ofar[2]), w->inv[2]);
    __m128 tn = _mm_max_ps(_mm_max_ps(nx, ny), _mm_max_ps(nz, w->vtmin));
    __m128 tf = _mm_min_ps(_mm_mul_ps(_mm_min_ps(_mm_min_ps(fx, fy), fz), _mm_set1_ps(RT_BOX_TFAR_SCALE)), w->vtmax);
    return (uint32_t)_mm_movemask_ps(_mm_cmple_ps(tn, tf));
}

static inline __m128 abs4(__m128 x) { return _mm_andnot_ps(_mm_set1_ps(-0.0f), x); }
static inline __m128 max3_4(__m128 a, __m128 b, __m128 c) { return _mm_max_ps(_mm_max_ps(a, b), c); }

// rt_tri_hit's decision for four triangles, operation for operation (the same products, differences and
// divisions in the same order, so the same floats lane by lane). A lane whose edge functions are uncertain
// (rt_edge_uncertain_) takes rt_tri_hit itself, which re-evaluates them in double. Returns the lanes hit, of `live`.
static inline uint32_t tri4_hit(const rt_bvh *bvh, const wide_ray *w, const rt_tri4 *b, uint32_t live)
{
    const rt_ray_pre *r = w->r;
    __m128 A[3], B[3], C[3];
    for (int a = 0; a < 3; a++) {
        __m128 o = _mm_set1_ps(r->org[a]);
        A[a] = _mm_sub_ps(_mm_load_ps(b->v[0][a]), o), B[a] = _mm_sub_ps(_mm_load_ps(b->v[1][a]), o);
        C[a] = _mm_sub_ps(_mm_load_ps(b->v[2][a]), o);
    }
    const __m128 sx = _mm_set1_ps(r->sx), sy = _mm_set1_ps(r->sy), sz = _mm_set1_ps(r->sz);
    const int kx = r->kx, ky = r->ky, kz = r->kz;
    __m128 Ax = _mm_sub_ps(A[kx], _mm_mul_ps(sx, A[kz])), Ay = _mm_sub_ps(A[ky], _mm_mul_ps(sy, A[kz]));
    __m128 Bx = _mm_sub_ps(B[kx], _mm_mul_ps(sx, B[kz])), By = _mm_sub_ps(B[ky], _mm_mul_ps(sy, B[kz]));
    __m128 Cx = _mm_sub_ps(C[kx], _mm_mul_ps(sx, C[kz])), Cy = _mm_sub_ps(C[ky], _mm_mul_ps(sy, C[kz]));
    __m128 pu = _mm_mul_ps(Cx, By), qu = _mm_mul_ps(Cy, Bx), pv = _mm_mul_ps(Ax, Cy), qv = _mm_mul_ps(Ay, Cx);
    __m128 pw = _mm_mul_ps(Bx, Ay), qw = _mm_mul_ps(By, Ax);
    __m128 U = _mm_sub_ps(pu, qu), V = _mm_sub_ps(pv, qv), W = _mm_sub_ps(pw, qw);
    const __m128 rel = _mm_set1_ps(RT_EDGE_REL_ERROR), zero = _mm_setzero_ps();
    __m128 unc = _mm_or_ps(_mm_or_ps(_mm_cmple_ps(abs4(U), _mm_mul_ps(rel, _mm_add_ps(abs4(pu), abs4(qu)))),
                                     _mm_cmple_ps(abs4(V), _mm_mul_ps(rel, _mm_add_ps(abs4(pv), abs4(qv))))),
                           _mm_cmple_ps(abs4(W), _mm_mul_ps(rel, _mm_add_ps(abs4(pw), abs4(qw)))));
    __m128 neg = _mm_or_ps(_mm_or_ps(_mm_cmplt_ps(U, zero), _mm_cmplt_ps(V, zero)), _mm_cmplt_ps(W, zero));
    __m128 pos = _mm_or_ps(_mm_or_ps(_mm_cmpgt_ps(U, zero), _mm_cmpgt_ps(V, zero)), _mm_cmpgt_ps(W, zero));
    __m128 det = _mm_add_ps(_mm_add_ps(U, V), W);
    __m128 ok = _mm_andnot_ps(_mm_and_ps(neg, pos), _mm_cmpneq_ps(det, zero));
    uint32_t hit = 0, unsure = (uint32_t)_mm_movemask_ps(unc) & live;
    if ((uint32_t)_mm_movemask_ps(ok) & live & ~unsure) {
        __m128 Az = _mm_mul_ps(sz, A[kz]), Bz = _mm_mul_ps(sz, B[kz]), Cz = _mm_mul_ps(sz, C[kz]);
        __m128 u = _mm_div_ps(V, det), v = _mm_div_ps(W, det);
        __m128 dB = _mm_sub_ps(Bz, Az), dC = _mm_sub_ps(Cz, Az);
        __m128 t = _mm_add_ps(_mm_add_ps(Az, _mm_mul_ps(u, dB)), _mm_mul_ps(v, dC));
        ok = _mm_and_ps(ok, _mm_and_ps(_mm_cmpge_ps(t, w->vtmin), _mm_cmplt_ps(t, w->vtmax)));
        __m128 dmax = max3_4(max3_4(abs4(A[0]), abs4(A[1]), abs4(A[2])), max3_4(abs4(B[0]), abs4(B[1]), abs4(B[2])),
                             max3_4(abs4(C[0]), abs4(C[1]), abs4(C[2])));
        __m128 xmax = max3_4(abs4(Ax), abs4(Bx), abs4(Cx)), ymax = max3_4(abs4(Ay), abs4(By), abs4(Cy));
        __m128 zmax = max3_4(abs4(Az), abs4(Bz), abs4(Cz));
        __m128 e1x = _mm_sub_ps(Bx, Ax), e1y = _mm_sub_ps(By, Ay), e2x = _mm_sub_ps(Cx, Ax), e2y = _mm_sub_ps(Cy, Ay);
        __m128 grad = _mm_add_ps(abs4(_mm_sub_ps(_mm_mul_ps(dB, e2y), _mm_mul_ps(dC, e1y))),
                                 abs4(_mm_sub_ps(_mm_mul_ps(dC, e1x), _mm_mul_ps(dB, e2x))));
        __m128 dsum = _mm_add_ps(abs4(dB), abs4(dC));
        __m128 dxy = _mm_mul_ps(_mm_set1_ps(RT_GAMMA(5) * 2.0f), dmax);
        __m128 num = _mm_add_ps(_mm_mul_ps(_mm_mul_ps(_mm_set1_ps(2.0f), dxy), grad),
                                _mm_mul_ps(_mm_mul_ps(_mm_mul_ps(_mm_set1_ps(8.0f * RT_GAMMA(2)), xmax), ymax), dsum));
        __m128 dt = _mm_add_ps(_mm_add_ps(_mm_div_ps(num, abs4(det)), _mm_mul_ps(_mm_set1_ps(RT_GAMMA(4)), dsum)),
                               _mm_mul_ps(_mm_set1_ps(RT_GAMMA(8)), zmax));
        ok = _mm_and_ps(ok, _mm_cmpgt_ps(t, dt));
        hit = (uint32_t)_mm_movemask_ps(ok) & live & ~unsure;
    }
    for (; unsure; unsure &= unsure - 1)
        if (tri_of_hit(bvh, r, b->tri[__builtin_ctz(unsure)], w->tmax)) hit |= 1u << __builtin_ctz(unsure);
    return hit;
}

// The lanes of a block whose leaf is among `leaves` (a mask of child slots).
static inline uint32_t block_live(const rt_tri4 *b, uint32_t leaves)
{
    __m128i bits = _mm_and_si128(_mm_load_si128((const __m128i *)b->lane_bit), _mm_set1_epi32((int)leaves));
    return (uint32_t)_mm_movemask_ps(_mm_castsi128_ps(_mm_cmpeq_epi32(bits, _mm_setzero_si128()))) ^ 15u;
}
#else
typedef struct wide_ray {
    const rt_ray_pre *r;
    float tmax;
} wide_ray;

static inline void wide_ray_init(wide_ray *w, const rt_ray_pre *r, float tmax) { w->r = r, w->tmax = tmax; }

static inline uint32_t tri4_hit(const rt_bvh *bvh, const wide_ray *w, const rt_tri4 *b, uint32_t live)
{
    uint32_t hit = 0;
    for (; live; live &= live - 1)
        if (tri_of_hit(bvh, w->r, b->tri[__builtin_ctz(live)], w->tmax)) hit |= 1u << __builtin_ctz(live);
    return hit;
}

static inline uint32_t block_live(const rt_tri4 *b, uint32_t leaves)
{
    uint32_t live = 0;
    for (int i = 0; i < 4; i++) live |= (uint32_t)((b->lane_bit[i] & leaves) != 0) << i;
    return live;
}

static inline uint32_t wide_boxes(const wide_ray *w, const rt_node4 *n)
{
    uint32_t mask = 0;
    for (uint32_t i = 0; i < n->count; i++) {
        float tnear, lo[3] = {n->lo[0][i], n->lo[1][i], n->lo[2][i]}, hi[3] = {n->hi[0][i], n->hi[1][i], n->hi[2][i]};
        mask |= (uint32_t)rt_box_hit(w->r, lo, hi, w->tmax, &tnear) << i;
    }
    return mask;
}
#endif

// A wide node has at most 4 children, so a step down pushes at most 3 (leaves are never pushed), and a node at
// depth d (<= RT_STACK_SIZE: the collapse only removes levels) is reached with at most 3 d entries on the stack.
#define WIDE_STACK (3u * RT_STACK_SIZE + 4u)

bool rt_wide_any_hit_(const rt_bvh *bvh, const rt_ray_pre *r, float tmax)
{
    wide_ray w;
    wide_ray_init(&w, r, tmax);
    uint32_t stack[WIDE_STACK];
    uint32_t sp = 0, ref = 0; // wide node 0, the root
    for (;;) {
        const rt_node4 *n = &bvh->wide[ref];
        uint32_t mask = wide_boxes(&w, n);
        // Leaves are tested at once (an occlusion query ends at the first hit, so the leaves close to the ray's path
        // come first), inner children go on in slot order, the rest on the stack. Any order gives the same answer.
        uint32_t leaves = mask & n->leaf_mask;
        if (leaves)
            for (uint32_t k = n->block_first; k < n->block_first + n->block_count; k++) {
                const rt_tri4 *b = &bvh->blocks[k];
                if ((b->bits & leaves) && tri4_hit(bvh, &w, b, block_live(b, leaves))) return true;
            }
        uint32_t inner = mask & ~n->leaf_mask;
        if (inner) {
            ref = n->child[__builtin_ctz(inner)];
            for (inner &= inner - 1; inner; inner &= inner - 1) stack[sp++] = n->child[__builtin_ctz(inner)];
            continue;
        }
        if (sp == 0) return false;
        ref = stack[--sp];
    }
}
