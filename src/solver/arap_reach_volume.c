/* arap-reach volume term: each global step projected back onto the ROI's rest volume along an ARAP-smooth field. */
#include "core/sort.h"
#include "solver/arap_reach_internal.h"
#include "solver/lanes4.h"

#include "solver/volume.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/*
 * Why inside the solver. The closed organic meshes lose or gain up to 30% of
 * their volume under ARAP on 30-50% drags (hard constraints and ours alike:
 * bending squeezes the inner side). The volume of what the ROI moves is
 *     V(x) = 1/6 Σ_{ROI faces} x_a · (x_b × x_c)
 * up to a constant: every face that touches a moving vertex has all its
 * corners in the ROI or its ring, and the ring is fixed, so the change of
 * this sum is the change of the whole mesh's volume, independent of the
 * origin -- provided the moving region is closed against the ring (every
 * edge with a moving end has two ROI faces, oppositely oriented), which
 * reach_volume_bind checks (else no volume term: an open patch sweeps no
 * defined volume).
 *
 * A band, not an equality: restoring every percent costs distortion
 * (measured on Spot, a 30% drag that loses 21%: restoring all of it raised
 * the 95th-percentile edge strain to 1.12× ARAP's, restoring to −8% kept it
 * at 0.99×), and a visitor does not see a few percent. So nothing happens
 * while V stays within V0 ± band × V_part (V_part: the part's own volume,
 * the patch closed by cones from the centre of its ring); the app's Volume
 * control (volume.h, von Funck et al. 2008) still restores V0 exactly.
 *
 * Outside the band, the constrained minimiser of E has A x = b − μ ∇V(x)
 * (A the global step's matrix, μ the multiplier): it moves along A⁻¹∇V. So
 * after a global step y that leaves the band, u = A⁻¹ ∇V(y) (one more
 * 3-column back substitution through L, and the handles' Woodbury
 * correction u ← u − W M⁻¹ Cᵀu), and the positions become y − λu with λ the
 * real root of smallest |λ| of the cubic V(y − λu) = the band's nearer edge
 * (the exact expansion of the triple products, volume.h's
 * cubic_smallest_real_root). A precomputed field carried by the rotations
 * was tried first and is not enough: where the rotations are far from
 * uniform it pushed the wrong vertices and the iteration ran away (Venus,
 * a 50% drag: edge strain 18× ARAP's). No real root, or a λ that would move
 * a vertex by more than a tenth of the ROI's diagonal in one iteration,
 * skips or shortens the step (counted); the next iterations go on.
 */

void reach_volume_free(reach_state_t *st)
{
    free(st->vol.slot);
    free(st->vol.pos);
    free(st->vol.dir);
    free(st->vol.grad);
    free(st->vol.u);
    memset(&st->vol, 0, sizeof st->vol);
}

/* Position of `j` in the sorted CSR row of `i`, or REACH_NONE. */
static uint32_t row_find(const lap_system_t *s, uint32_t i, uint32_t j)
{
    return sort_find_u32(s->nbr, s->nbr_offset[i], s->nbr_offset[i + 1], j); /* REACH_NONE if absent */
}

/* Is the moving region closed against the ring? Every edge of the ROI's
 * faces with a moving end must be walked exactly once in each direction (a
 * consistently oriented manifold there): one count per directed CSR entry.
 * `slots` (3 per face, may be NULL: searched) are the faces' directed edges'
 * CSR entries as the cotangent pass found them (lap_system_t.face_slot). */
static int moving_region_closed(const reach_state_t *st, const uint32_t *faces, const uint32_t *slots, uint32_t nf,
                                int *closed)
{
    const lap_system_t *s = &st->sys;
    uint32_t nnz = s->nbr_offset[s->n];
    uint8_t *walked = calloc(nnz ? nnz : 1, 1);
    if (!walked)
        return MT_ERR_NOMEM;
    *closed = 1;
    for (uint32_t f = 0; f < nf && *closed; f++)
        for (int k = 0; k < 3; k++) {
            uint32_t e = slots ? slots[3 * f + k] : row_find(s, faces[3 * f + k], faces[3 * f + (k + 1) % 3]);
            if (e == REACH_NONE || walked[e]++) /* an edge the CSR lacks, or walked twice one way */
                *closed = 0;
        }
    for (uint32_t i = 0; i < s->n && *closed; i++)
        for (uint32_t e = s->nbr_offset[i]; e < s->nbr_offset[i + 1]; e++) {
            uint32_t j = s->nbr[e];
            if (s->free_index[i] == UINT32_MAX && s->free_index[j] == UINT32_MAX)
                continue; /* ring-ring edges never move */
            if (walked[e] != 1) {
                *closed = 0;
                break;
            }
        }
    free(walked);
    return 0;
}

/* x_a · (x_b × x_c) */
static double triple(const double *a, const double *b, const double *c)
{
    return a[0] * (b[1] * c[2] - b[2] * c[1]) + a[1] * (b[2] * c[0] - b[0] * c[2]) +
           a[2] * (b[0] * c[1] - b[1] * c[0]);
}

/* Position of ROI vertex i in v (n_u×3 column-major over the unknowns; fixed
 * vertices at rest; v NULL: the rest shape), about the ROI's centre (the
 * triple products cancel less far from the origin). */
static void corner(const reach_state_t *st, const double *v, uint32_t i, double p[3])
{
    uint32_t r = st->sys.free_index[i];
    for (int q = 0; q < 3; q++)
        p[q] = (r == UINT32_MAX || !v ? st->sys.rest[3 * (size_t)i + q] : v[(size_t)q * st->nu + r]) -
               st->vol.centre[q];
}

int reach_volume_bind(reach_state_t *st, const mt_solver_roi_t *roi, mt_diag_t *d)
{
    memset(&st->vol, 0, sizeof st->vol);
    uint32_t nf = 0, n = st->n, nu = st->nu;
    if (st->par.no_volume || !nu || !roi->faces)
        return 0;
    uint32_t *faces = malloc(sizeof(uint32_t) * 3 * (size_t)(roi->face_count ? roi->face_count : 1));
    const uint32_t *face_slot = st->sys.face_slot && st->sys.face_count == roi->face_count ? st->sys.face_slot : NULL;
    uint32_t *slots = face_slot ? malloc(sizeof(uint32_t) * 3 * (size_t)roi->face_count) : NULL;
    if (!faces || (face_slot && !slots)) {
        free(faces), free(slots);
        return mt_diag_set(d, MT_ERR_NOMEM, "out of memory for the volume term");
    }
    for (uint32_t f = 0; f < roi->face_count; f++) {
        const uint32_t *c = roi->faces + 3 * (size_t)f;
        if (c[0] >= n || c[1] >= n || c[2] >= n || c[0] == c[1] || c[1] == c[2] || c[0] == c[2])
            continue;
        if (st->sys.free_index[c[0]] == UINT32_MAX && st->sys.free_index[c[1]] == UINT32_MAX &&
            st->sys.free_index[c[2]] == UINT32_MAX)
            continue; /* a ring face never changes */
        if (slots)
            memcpy(slots + 3 * (size_t)nf, face_slot + 3 * (size_t)f, sizeof(uint32_t) * 3);
        memcpy(faces + 3 * (size_t)nf++, c, sizeof(uint32_t) * 3);
    }
    int closed = 0;
    int rc = moving_region_closed(st, faces, slots, nf, &closed);
    free(slots);
    if (rc || !closed || !nf) {
        free(faces);
        return rc ? mt_diag_set(d, rc, "out of memory for the volume term") : 0;
    }
    /* Every unknown must be on a face, or its volume gradient is undefined there. */
    uint8_t *used = calloc(nu, 1);
    if (!used) {
        free(faces);
        return mt_diag_set(d, MT_ERR_NOMEM, "out of memory for the volume term");
    }
    for (uint32_t k = 0; k < 3 * nf; k++)
        if (st->sys.free_index[faces[k]] != UINT32_MAX)
            used[st->sys.free_index[faces[k]]] = 1;
    uint32_t unused = 0;
    for (uint32_t r = 0; r < nu; r++)
        unused += !used[r];
    free(used);
    if (unused) {
        free(faces);
        return 0;
    }
    /* Corner slots: unknown rows first, then the fixed corners in order of appearance. */
    uint32_t *fixed_of = malloc(sizeof(uint32_t) * n);
    st->vol.slot = malloc(sizeof(uint32_t) * 3 * (size_t)nf);
    if (!fixed_of || !st->vol.slot) {
        free(fixed_of), free(faces);
        reach_volume_free(st);
        return mt_diag_set(d, MT_ERR_NOMEM, "out of memory for the volume term");
    }
    for (uint32_t i = 0; i < n; i++)
        fixed_of[i] = REACH_NONE;
    uint32_t fixed = 0;
    for (uint32_t k = 0; k < 3 * nf; k++) {
        uint32_t v = faces[k], r = st->sys.free_index[v];
        if (r == UINT32_MAX && fixed_of[v] == REACH_NONE)
            fixed_of[v] = fixed++;
        st->vol.slot[k] = r != UINT32_MAX ? r : nu + fixed_of[v];
    }
    st->vol.face_count = nf;
    st->vol.fixed = fixed;
    double c[3] = {0, 0, 0};
    for (uint32_t i = 0; i < n; i++)
        for (int q = 0; q < 3; q++)
            c[q] += st->sys.rest[3 * (size_t)i + q] / n;
    memcpy(st->vol.centre, c, sizeof c);
    size_t rows = (size_t)nu + fixed;
    st->vol.u = malloc(sizeof(double) * 3 * nu);
    st->vol.grad = malloc(sizeof(double) * (3 * (size_t)nu + 1)); /* a double of padding: gradient6's row stores */
    /* One double past the last row: the kernels load a row's three as one
     * 4-wide vector (cubic_of). */
    st->vol.pos = calloc(3 * rows + 1, sizeof(double));
    st->vol.dir = calloc(3 * rows + 1, sizeof(double));
    if (!st->vol.u || !st->vol.grad || !st->vol.pos || !st->vol.dir) {
        free(fixed_of), free(faces);
        reach_volume_free(st);
        return mt_diag_set(d, MT_ERR_NOMEM, "out of memory for the volume term");
    }
    for (uint32_t i = 0; i < n; i++)
        if (fixed_of[i] != REACH_NONE)
            corner(st, NULL, i, st->vol.pos + 3 * ((size_t)nu + fixed_of[i]));
    free(fixed_of);
    /* The part's own volume, the scale of the band: the patch closed by cones
     * from the centre of its ring (for one ring loop, nearly the flat cap);
     * summed in the same pass over the faces as the rest volume. */
    double ring_c[3] = {0, 0, 0}, vp = 0.0;
    uint32_t rn = 0;
    for (uint32_t i = 0; i < n; i++)
        if (st->sys.role[i] == MT_SOLVER_BOUNDARY) {
            for (int q = 0; q < 3; q++)
                ring_c[q] += st->sys.rest[3 * (size_t)i + q];
            rn++;
        }
    for (int q = 0; q < 3; q++)
        ring_c[q] = rn ? ring_c[q] / rn : c[q];
    double v0 = 0.0;
    for (uint32_t f = 0; f < nf; f++) {
        /* corner() at rest, written out (as calls and loops over the
         * coordinates they were half of this bind). */
        const double *a = st->sys.rest + 3 * (size_t)faces[3 * f], *b = st->sys.rest + 3 * (size_t)faces[3 * f + 1],
                     *e = st->sys.rest + 3 * (size_t)faces[3 * f + 2];
        const double p[3][3] = {{a[0] - c[0], a[1] - c[1], a[2] - c[2]},
                                {b[0] - c[0], b[1] - c[1], b[2] - c[2]},
                                {e[0] - c[0], e[1] - c[1], e[2] - c[2]}};
        const double pr[3][3] = {{a[0] - ring_c[0], a[1] - ring_c[1], a[2] - ring_c[2]},
                                 {b[0] - ring_c[0], b[1] - ring_c[1], b[2] - ring_c[2]},
                                 {e[0] - ring_c[0], e[1] - ring_c[1], e[2] - ring_c[2]}};
        v0 += triple(p[0], p[1], p[2]) / 6.0;
        vp += triple(pr[0], pr[1], pr[2]) / 6.0;
    }
    st->vol.rest = v0;
    free(faces);
    st->vol.part = fabs(vp);
    st->vol.scale = st->vol.part;
    st->vol.active = 1;
    return 0;
}

/* pos ← v about the centre, interleaved (the fixed tail stays). */
REACH_CLONES static void gather(reach_state_t *st, const double *v)
{
    uint32_t nu = st->nu, r = 0;
    double *p = st->vol.pos;
    const double *c = st->vol.centre;
    /* Four rows at a time while a row follows (store_rows4: the fixed tail must not be touched). */
    for (; r + LANES4 < nu; r += LANES4) {
        v4d_t col[3];
#pragma GCC unroll 3
        for (int k = 0; k < 3; k++) {
            load4(col + k, v + (size_t)k * nu + r);
            col[k] -= c[k];
        }
        store_rows4(col, p + 3 * (size_t)r);
    }
    for (; r < nu; r++) {
        p[3 * (size_t)r] = v[r] - c[0];
        p[3 * (size_t)r + 1] = v[nu + r] - c[1];
        p[3 * (size_t)r + 2] = v[2 * (size_t)nu + r] - c[2];
    }
}

/* V of the ROI faces at positions v (the per-iteration test of the band):
 * one pass over interleaved corners. */
double reach_volume_of(reach_state_t *st, const double *v)
{
    gather(st, v);
    const double *p = st->vol.pos;
    const uint32_t *sl = st->vol.slot;
    double s = 0.0;
    for (uint32_t f = 0; f < st->vol.face_count; f++, sl += 3)
        s += triple(p + 3 * (size_t)sl[0], p + 3 * (size_t)sl[1], p + 3 * (size_t)sl[2]);
    return s / 6.0;
}

/* Three-vectors of scalars or of lanes alike: o = a × b, a·b, a·(b × c) (triple()). */
#define CROSS(o, a, b)                                                                                         \
    ((o)[0] = (a)[1] * (b)[2] - (a)[2] * (b)[1], (o)[1] = (a)[2] * (b)[0] - (a)[0] * (b)[2],                   \
     (o)[2] = (a)[0] * (b)[1] - (a)[1] * (b)[0])
#define DOT(a, b) ((a)[0] * (b)[0] + (a)[1] * (b)[1] + (a)[2] * (b)[2])
#define TRIPLE(a, b, c)                                                                                        \
    ((a)[0] * ((b)[1] * (c)[2] - (b)[2] * (c)[1]) + (a)[1] * ((b)[2] * (c)[0] - (b)[0] * (c)[2]) +             \
     (a)[2] * ((b)[0] * (c)[1] - (b)[1] * (c)[0]))
/* One face's four terms, t[0] for k0 (to subtract) ... t[3] for k3, from
 * corners pa..qc (3 scalars or 3 lanes each): the same expressions for
 * one face and for four. */
#define CUBIC_TERMS(T, t, pa, pb, pc, qa, qb, qc)                                                              \
    do {                                                                                                       \
        T bc[3], ca[3], ab[3];                                                                                 \
        CROSS(bc, qb, qc), CROSS(ca, qc, qa), CROSS(ab, qa, qb);                                               \
        t[1] = pa[0] * bc[0] + pa[1] * bc[1] + pa[2] * bc[2] + pb[0] * ca[0] + pb[1] * ca[1] + pb[2] * ca[2] + \
               pc[0] * ab[0] + pc[1] * ab[1] + pc[2] * ab[2]; /* one sum of nine, left to right, as before */     \
        t[0] = DOT(qa, bc);                                                                                    \
        t[2] = TRIPLE(qa, pb, pc) + TRIPLE(qb, pc, pa) + TRIPLE(qc, pa, pb);                                   \
        t[3] = TRIPLE(pa, pb, pc);                                                                             \
    } while (0)

/* Corner k of faces sl[0..3] (slots of 3 per face) from rows of v, as three
 * lanes (x, y, z): four row loads and a transpose (each row one 4-wide load:
 * the arrays have a double of padding past the last row). */
__attribute__((always_inline)) static inline void corners4(const double *v, const uint32_t *sl, int k, v4d_t out[3])
{
    v4d_t in[4], t[4];
#pragma GCC unroll 4
    for (int l = 0; l < LANES4; l++)
        load4(in + l, v + 3 * (size_t)sl[3 * l + k]);
    transpose4(in, t);
    out[0] = t[0], out[1] = t[1], out[2] = t[2];
}

/* g += b × e */
static inline void add_cross(double *g, const double *b, const double *e)
{
    g[0] += b[1] * e[2] - b[2] * e[1];
    g[1] += b[2] * e[0] - b[0] * e[2];
    g[2] += b[0] * e[1] - b[1] * e[0];
}

/* g ← (6 ∇V at pos) interleaved: ∂/∂x_a of x_a·(x_b × x_c) is x_b × x_c;
 * the fixed corners' share is dropped. Four faces at a time: the corners
 * gathered as rows and transposed into lanes, the crosses there, and back
 * to rows by a transpose whose fourth column is −0 (x + −0 = x, so a row's
 * 4-wide add leaves the next row's first double as it is: g has a double of
 * padding past its last row). The rows are added face by face in the
 * faces' order, a, b, c, as the scalar loop does: the same bits. */
REACH_CLONES static void gradient6(reach_state_t *st, double *g)
{
    uint32_t nu = st->nu, nf = st->vol.face_count, f = 0;
    const double *p = st->vol.pos;
    memset(g, 0, sizeof(double) * (3 * (size_t)nu + 1));
    const uint32_t *sl = st->vol.slot;
    const v4d_t nz = {-0.0, -0.0, -0.0, -0.0};
    for (; f + LANES4 <= nf; f += LANES4, sl += 3 * LANES4) {
        v4d_t a[3], b[3], c[3], x[3][4], rows[3][4];
        corners4(p, sl, 0, a), corners4(p, sl, 1, b), corners4(p, sl, 2, c);
        CROSS(x[0], b, c), CROSS(x[1], c, a), CROSS(x[2], a, b);
        for (int k = 0; k < 3; k++) {
            x[k][3] = nz;
            transpose4(x[k], rows[k]);
        }
#pragma GCC unroll 4
        for (int l = 0; l < LANES4; l++)
            for (int k = 0; k < 3; k++) {
                uint32_t r = sl[3 * l + k];
                if (r < nu) {
                    v4d_t v;
                    load4(&v, g + 3 * (size_t)r);
                    v += rows[k][l];
                    store4(g + 3 * (size_t)r, &v);
                }
            }
    }
    for (; f < nf; f++, sl += 3) {
        /* The three corners written out (a loop over k with (k + 1) % 3
         * took twice the instructions); the same sums in the same order. */
        uint32_t ra = sl[0], rb = sl[1], rc = sl[2];
        const double *a = p + 3 * (size_t)ra, *b = p + 3 * (size_t)rb, *c = p + 3 * (size_t)rc;
        if (ra < nu)
            add_cross(g + 3 * (size_t)ra, b, c);
        if (rb < nu)
            add_cross(g + 3 * (size_t)rb, c, a);
        if (rc < nu)
            add_cross(g + 3 * (size_t)rc, a, b);
    }
}
/* Column-major out ← interleaved g / 6. */
REACH_CLONES static void to_columns(uint32_t nu, const double *g, double *out)
{
    uint32_t r = 0;
    for (; r + LANES4 <= nu; r += LANES4) { /* g has a double of padding */
        v4d_t col[3];
        load_rows4(g + 3 * (size_t)r, col);
#pragma GCC unroll 3
        for (int k = 0; k < 3; k++) {
            col[k] /= 6.0;
            store4(out + (size_t)k * nu + r, col + k);
        }
    }
    for (; r < nu; r++) {
        out[r] = g[3 * (size_t)r] / 6.0;
        out[nu + r] = g[3 * (size_t)r + 1] / 6.0;
        out[2 * (size_t)nu + r] = g[3 * (size_t)r + 2] / 6.0;
    }
}

/* Why ∇V at x rides along: while a drag holds the part outside the band
 * the projection acts every iteration, and its direction's own back
 * substitution cost as much as the global step's (1.4 ms of 9 at ROI 10k).
 * Solved with the step's right-hand sides (6 columns, one pass over L), the
 * direction is A⁻¹∇V at the iterate x instead of at the step y: a
 * function of x still (what Anderson acceleration needs), equal to the other
 * at the fixed point up to O(|y − x|), and the root along it still lands
 * exactly on the band's edge. */
int reach_volume_prepare(reach_state_t *st, double *g)
{
    if (!st->vol.active || !st->vol.hot)
        return 0;
    gather(st, st->x);
    gradient6(st, st->vol.grad);
    to_columns(st->nu, st->vol.grad, g);
    return 1;
}

/* 6 V(p − λq) = k[0] λ³ + k[1] λ² + k[2] λ + k[3] over the faces, p and q
 * interleaved rows (fixed corners: q = 0):
 *   k3 = Σ_f p_a·(p_b × p_c),  k2 = −Σ_f q_a·(p_b × p_c) + q_b·(p_c × p_a) + q_c·(p_a × p_b),
 *   k1 = Σ_f p_a·(q_b × q_c) + p_b·(q_c × q_a) + p_c·(q_a × q_b),  k0 = −Σ_f q_a·(q_b × q_c):
 * one pass (the exact expansion of the triple products).
 *
 * Four faces at a time in lanes: 150 instructions a face scalar (the
 * products waiting on one another), 55 in lanes at ROI 10k. The
 * four faces' terms are added to the sums one face after another, in the
 * faces' order, as the scalar loop does: the same bits. */
REACH_CLONES static void cubic_of(const reach_state_t *st, const double *p, const double *q, double k[4])
{
    double k3 = 0.0, k2 = 0.0, k1 = 0.0, k0 = 0.0;
    const uint32_t *sl = st->vol.slot;
    uint32_t f = 0, nf = st->vol.face_count;
    for (; f + LANES4 <= nf; f += LANES4, sl += 3 * LANES4) {
        v4d_t pa[3], pb[3], pc[3], qa[3], qb[3], qc[3], t[4];
        corners4(p, sl, 0, pa), corners4(p, sl, 1, pb), corners4(p, sl, 2, pc);
        corners4(q, sl, 0, qa), corners4(q, sl, 1, qb), corners4(q, sl, 2, qc);
        CUBIC_TERMS(v4d_t, t, pa, pb, pc, qa, qb, qc);
        for (int l = 0; l < LANES4; l++)
            k1 += t[1][l], k0 -= t[0][l], k2 -= t[2][l], k3 += t[3][l];
    }
    for (; f < nf; f++, sl += 3) {
        const double *pa = p + 3 * (size_t)sl[0], *pb = p + 3 * (size_t)sl[1], *pc = p + 3 * (size_t)sl[2];
        const double *qa = q + 3 * (size_t)sl[0], *qb = q + 3 * (size_t)sl[1], *qc = q + 3 * (size_t)sl[2];
        double t[4];
        CUBIC_TERMS(double, t, pa, pb, pc, qa, qb, qc);
        k1 += t[1], k0 -= t[0], k2 -= t[2], k3 += t[3];
    }
    k[0] = k0, k[1] = k1, k[2] = k2, k[3] = k3;
}

/* dir ← u interleaved (the fixed tail stays zero); returns max |u_r|². */
REACH_CLONES static double gather_dir(reach_state_t *st, const double *u)
{
    uint32_t nu = st->nu, r = 0;
    double *q = st->vol.dir, umax = 0.0;
    v4d_t m = {0.0, 0.0, 0.0, 0.0};
    for (; r + LANES4 < nu; r += LANES4) { /* as gather() */
        v4d_t col[3];
        load4(col, u + r), load4(col + 1, u + nu + r), load4(col + 2, u + 2 * (size_t)nu + r);
        store_rows4(col, q + 3 * (size_t)r);
        v4d_t s2 = col[0] * col[0] + col[1] * col[1] + col[2] * col[2];
        m = SEL4(s2 > m, s2, m); /* fmax's choice: a NaN is passed over */
    }
    for (int l = 0; l < LANES4; l++)
        umax = fmax(umax, m[l]);
    for (; r < nu; r++) {
        double ux = u[r], uy = u[nu + r], uz = u[2 * (size_t)nu + r];
        q[3 * (size_t)r] = ux, q[3 * (size_t)r + 1] = uy, q[3 * (size_t)r + 2] = uz;
        umax = fmax(umax, ux * ux + uy * uy + uz * uz);
    }
    return umax;
}

int reach_volume_project(reach_state_t *st, double *y, double *Lx)
{
    if (!st->vol.active)
        return 0;
    uint32_t nu = st->nu;
    const lap_system_t *s = &st->sys;
    double band = st->par.volume_band * st->vol.scale, k[4], v, goal, umax = 0.0, *u = Lx;
    if (Lx) {
        /* The direction came with the step (the projection acted on the
         * last step and usually acts again): V(y) and the cubic along u in
         * one pass over the faces, where a test of V(y) first and the cubic
         * after took two (0.3 ms at ROI 10k). The Woodbury correction is
         * then spent on the iterations that end inside the band too. */
        reach_woodbury_direction(st, u);
        gather(st, y);
        umax = gather_dir(st, u);
        cubic_of(st, st->vol.pos, st->vol.dir, k);
        v = k[3] / 6.0;
    } else {
        v = reach_volume_of(st, y); /* inside the band nothing more is done: the usual case */
    }
    st->vol.hot = 0;
    if (v > st->vol.rest + band)
        goal = st->vol.rest + band;
    else if (v < st->vol.rest - band)
        goal = st->vol.rest - band;
    else
        return 0;
    st->vol.hot = 1;
    if (!Lx) {
        /* u = A⁻¹ ∇V(y): through L, then the handles' Woodbury correction. */
        u = st->vol.u;
        gradient6(st, st->vol.grad);
        to_columns(nu, st->vol.grad, u);
        mt_diag_t d;
        if (sparse_factor_solve_rows(st->sys.ctx, st->sys.factor, u, u, 3, &d)) {
            st->vol.skipped++;
            return 0;
        }
        reach_woodbury_direction(st, u);
        umax = gather_dir(st, u);
        cubic_of(st, st->vol.pos, st->vol.dir, k);
    }
    /* Outside the band: back to its nearer edge. */
    double coef[4] = {k[0], k[1], k[2], 6.0 * v - 6.0 * goal}, lambda = 0.0;
    if (cubic_smallest_real_root(coef, &lambda)) {
        st->vol.skipped++;
        return 0;
    }
    double reach = fabs(lambda) * sqrt(umax), cap = 0.1 * s->diagonal;
    if (!isfinite(reach)) {
        st->vol.skipped++;
        return 0;
    }
    if (reach > cap) {
        lambda *= cap / reach;
        st->vol.skipped++;
    }
    for (size_t i = 0; i < 3 * (size_t)nu; i++)
        y[i] -= lambda * u[i];
    st->vol.lambda = lambda;
    return 0;
}
