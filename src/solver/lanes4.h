/* 4-wide lanes of doubles for the solvers' kernels (GCC's vector extension): the types, a lane select, a 4×4 transpose, unaligned loads. */
#ifndef MT_SOLVER_LANES4_H
#define MT_SOLVER_LANES4_H

/* Four clusters, rows or faces side by side in 4-wide vectors: AVX2 where
 * the CPU has it, SSE2 pairs elsewhere (the kernels are built for both,
 * REACH_CLONES). Each lane does exactly the scalar code's operations in
 * its order (no contraction in C11 mode), so the results are the scalar
 * code's bits. Only always_inline functions take them, by pointer: no
 * vector crosses a call (the AVX and the baseline calling conventions pass
 * them differently). */
#define LANES4 4
typedef double v4d_t __attribute__((vector_size(8 * LANES4)));
typedef long long v4m_t __attribute__((vector_size(8 * LANES4)));

/* Lane by lane, k ? a : b (k: all ones or zero per lane). A macro, as
 * no vector crosses a call (GCC and clang warn that the AVX and the
 * baseline calling conventions pass them differently). */
#define SEL4(k, a, b) ((v4d_t)(((v4m_t)(a) & (k)) | ((v4m_t)(b) & ~(k))))

/* The four rows of a 4×4 block to its four columns (out[i] lane l = row
 * l's entry i): two rounds of shuffles in registers. Vectors pass by
 * pointer (see SEL4). */
/* __builtin_shufflevector: GCC 12 and clang both have it. */
#define SHUF4(a, b, ...) __builtin_shufflevector((a), (b), __VA_ARGS__)
__attribute__((always_inline)) static inline void transpose4(const v4d_t in[4], v4d_t out[4])
{
    v4d_t a = in[0], b = in[1], c = in[2], d = in[3];
    v4d_t t0 = SHUF4(a, b, 0, 4, 2, 6), t1 = SHUF4(a, b, 1, 5, 3, 7);
    v4d_t t2 = SHUF4(c, d, 0, 4, 2, 6), t3 = SHUF4(c, d, 1, 5, 3, 7);
    out[0] = SHUF4(t0, t2, 0, 1, 4, 5), out[1] = SHUF4(t1, t3, 0, 1, 4, 5);
    out[2] = SHUF4(t0, t2, 2, 3, 6, 7), out[3] = SHUF4(t1, t3, 2, 3, 6, 7);
}

/* Four doubles from or to memory aligned to a double only (the vector
 * type assumes 32 bytes): one unaligned vector load or store. (Through
 * memcpy, GCC 12 copied the rows to the stack in a loop and read them
 * back: nine instructions a row.) */
typedef double v4u_t __attribute__((vector_size(8 * LANES4), aligned(8), may_alias));
__attribute__((always_inline)) static inline void load4(v4d_t *v, const double *p)
{
    *v = *(const v4u_t *)p;
}
__attribute__((always_inline)) static inline void store4(double *p, const v4d_t *v)
{
    *(v4u_t *)p = *v;
}

/* Rows r..r+3 of three columns (c[k] lane l = column k of row r + l) as
 * interleaved rows of three at rows (rows + 3 (r + l)): a transpose and
 * four 4-wide stores, in order, each writing its row's three and the next
 * row's first double, which the next store (or the caller's next row)
 * overwrites -- so the row after r + 3 must be one the caller writes after. */
__attribute__((always_inline)) static inline void store_rows4(const v4d_t c[3], double *rows)
{
    v4d_t in[4] = {c[0], c[1], c[2], {0.0, 0.0, 0.0, 0.0}}, t[4];
    transpose4(in, t);
#pragma GCC unroll 4
    for (int l = 0; l < LANES4; l++)
        store4(rows + 3 * l, t + l);
}

/* The other way: four interleaved rows of three (a double readable past
 * the fourth) to three column vectors. */
__attribute__((always_inline)) static inline void load_rows4(const double *rows, v4d_t c[3])
{
    v4d_t in[4], t[4];
#pragma GCC unroll 4
    for (int l = 0; l < LANES4; l++)
        load4(in + l, rows + 3 * l);
    transpose4(in, t);
    c[0] = t[0], c[1] = t[1], c[2] = t[2];
}

#endif
