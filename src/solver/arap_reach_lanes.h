/* arap-reach's 4-wide lanes (GCC's vector extension): the types, a lane select, a 4×4 transpose, unaligned loads. */
#ifndef MT_SOLVER_ARAP_REACH_LANES_H
#define MT_SOLVER_ARAP_REACH_LANES_H

/* Four clusters, rows or faces side by side in 4-wide vectors: AVX2 where
 * the CPU has it, SSE2 pairs elsewhere (the kernels are built for both,
 * REACH_CLONES). Each lane does exactly the scalar code's operations in
 * its order (no contraction in C11 mode), so the results are the scalar
 * code's bits. Only always_inline functions take them, by pointer: no
 * vector crosses a call (the AVX and the baseline calling conventions pass
 * them differently). */
#define REACH_LANES 4
typedef double reach_v4 __attribute__((vector_size(8 * REACH_LANES)));
typedef long long reach_m4 __attribute__((vector_size(8 * REACH_LANES)));

/* Lane by lane, k ? a : b (k: all ones or zero per lane). A macro, as
 * no vector crosses a call (GCC and clang warn that the AVX and the
 * baseline calling conventions pass them differently). */
#define SEL4(k, a, b) ((reach_v4)(((reach_m4)(a) & (k)) | ((reach_m4)(b) & ~(k))))

/* The four rows of a 4×4 block to its four columns (out[i] lane l = row
 * l's entry i): two rounds of shuffles in registers. Vectors pass by
 * pointer (see SEL4). */
/* __builtin_shufflevector: GCC 12 and clang both have it. */
#define SHUF4(a, b, ...) __builtin_shufflevector((a), (b), __VA_ARGS__)
__attribute__((always_inline)) static inline void transpose4(const reach_v4 in[4], reach_v4 out[4])
{
    reach_v4 a = in[0], b = in[1], c = in[2], d = in[3];
    reach_v4 t0 = SHUF4(a, b, 0, 4, 2, 6), t1 = SHUF4(a, b, 1, 5, 3, 7);
    reach_v4 t2 = SHUF4(c, d, 0, 4, 2, 6), t3 = SHUF4(c, d, 1, 5, 3, 7);
    out[0] = SHUF4(t0, t2, 0, 1, 4, 5), out[1] = SHUF4(t1, t3, 0, 1, 4, 5);
    out[2] = SHUF4(t0, t2, 2, 3, 6, 7), out[3] = SHUF4(t1, t3, 2, 3, 6, 7);
}

/* Four doubles from or to memory aligned to a double only (the vector
 * type assumes 32 bytes): one unaligned vector load or store. (Through
 * memcpy, GCC 12 copied the rows to the stack in a loop and read them
 * back: nine instructions a row.) */
typedef double reach_v4u __attribute__((vector_size(8 * REACH_LANES), aligned(8), may_alias));
__attribute__((always_inline)) static inline void load4(reach_v4 *v, const double *p)
{
    *v = *(const reach_v4u *)p;
}
__attribute__((always_inline)) static inline void store4(double *p, const reach_v4 *v)
{
    *(reach_v4u *)p = *v;
}

#endif
