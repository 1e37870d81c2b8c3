/* Volume preservation, the two per-frame passes (field f and the cubic's face sums), portable C and AVX2+FMA chosen at run time. */
#include "solver/volume_internal.h"

#include <float.h>
#include <math.h>

bool volume__cpu_has_avx2(void)
{
#if defined(__x86_64__) && defined(__GNUC__)
    /* libgcc has initialised the CPU model by the time main runs, so this
     * only reads it (no __builtin_cpu_init: it writes, and binds may run on
     * several threads). */
    return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
#else
    return false;
#endif
}

/* ---- one frame ------------------------------------------------------------- */

/* The field of every block, portable C: per lane, S = Σ p·q and c = Σ p × q
 * over the ring with q = b_k - b_i, then f = w (u_s S + U c). Returns
 * max |f|², or NaN when a value is not finite. */
static double field_blocks_portable(const volume_state_t *s, const float *pos)
{
    float fmax2 = 0.0f;
    bool bad = false;
    const uint32_t L = VOLUME_LANES;
    for (uint32_t b = 0; b < s->block_count; b++) {
        const float *u = s->blk_u + (size_t)b * 12 * L;
        float *f = s->blk_f + (size_t)b * 3 * L;
        for (uint32_t l = 0; l < L; l++) {
            const float *bi = pos + s->blk_self[b * L + l];
            float S = 0.0f, cx = 0.0f, cy = 0.0f, cz = 0.0f;
            for (uint32_t slot = s->blk_off[b]; slot < s->blk_off[b + 1]; slot++) {
                const float *bk = pos + s->ell_idx[(size_t)slot * L + l];
                const float *p = s->ell_p + (size_t)slot * 3 * L + l;
                float px = p[0], py = p[L], pz = p[2 * L];
                float qx = bk[0] - bi[0], qy = bk[1] - bi[1], qz = bk[2] - bi[2];
                S += px * qx + py * qy + pz * qz;
                cx += py * qz - pz * qy;
                cy += pz * qx - px * qz;
                cz += px * qy - py * qx;
            }
            float w = s->blk_w[b * L + l];
            for (uint32_t c = 0; c < 3; c++)
                f[c * L + l] = w * (u[c * L + l] * S + u[(3 + 3 * c) * L + l] * cx +
                                    u[(4 + 3 * c) * L + l] * cy + u[(5 + 3 * c) * L + l] * cz);
            float m2 = f[l] * f[l] + f[L + l] * f[L + l] + f[2 * L + l] * f[2 * L + l];
            fmax2 = m2 > fmax2 ? m2 : fmax2;
            bad |= !(m2 < FLT_MAX);
        }
    }
    return bad ? NAN : fmax2;
}

#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>

/* The same with AVX2: one block = one register per quantity, the ring
 * neighbours fetched by gathers. Chosen at bind when the CPU has AVX2+FMA
 * (the build stays baseline x86-64). */
__attribute__((target("avx2,fma"))) static double field_blocks_avx2(const volume_state_t *s,
                                                                    const float *pos)
{
    const uint32_t L = VOLUME_LANES;
    const __m256 big = _mm256_set1_ps(FLT_MAX);
    __m256 vmax = _mm256_setzero_ps(), vbad = vmax;
    for (uint32_t b = 0; b < s->block_count; b++) {
        __m256i self = _mm256_loadu_si256((const __m256i *)(s->blk_self + b * L));
        __m256 bx = _mm256_i32gather_ps(pos, self, 4);
        __m256 by = _mm256_i32gather_ps(pos + 1, self, 4);
        __m256 bz = _mm256_i32gather_ps(pos + 2, self, 4);
        __m256 S = _mm256_setzero_ps(), cx = S, cy = S, cz = S;
        for (uint32_t slot = s->blk_off[b]; slot < s->blk_off[b + 1]; slot++) {
            __m256i k = _mm256_loadu_si256((const __m256i *)(s->ell_idx + (size_t)slot * L));
            const float *p = s->ell_p + (size_t)slot * 3 * L;
            __m256 px = _mm256_loadu_ps(p), py = _mm256_loadu_ps(p + L);
            __m256 pz = _mm256_loadu_ps(p + 2 * L);
            __m256 qx = _mm256_sub_ps(_mm256_i32gather_ps(pos, k, 4), bx);
            __m256 qy = _mm256_sub_ps(_mm256_i32gather_ps(pos + 1, k, 4), by);
            __m256 qz = _mm256_sub_ps(_mm256_i32gather_ps(pos + 2, k, 4), bz);
            S = _mm256_fmadd_ps(px, qx, _mm256_fmadd_ps(py, qy, _mm256_fmadd_ps(pz, qz, S)));
            cx = _mm256_fmadd_ps(py, qz, _mm256_fnmadd_ps(pz, qy, cx));
            cy = _mm256_fmadd_ps(pz, qx, _mm256_fnmadd_ps(px, qz, cy));
            cz = _mm256_fmadd_ps(px, qy, _mm256_fnmadd_ps(py, qx, cz));
        }
        const float *u = s->blk_u + (size_t)b * 12 * L;
        __m256 w = _mm256_loadu_ps(s->blk_w + b * L);
        float *f = s->blk_f + (size_t)b * 3 * L;
        __m256 m2 = _mm256_setzero_ps();
        for (int c = 0; c < 3; c++) {
            __m256 v = _mm256_mul_ps(_mm256_loadu_ps(u + c * L), S);
            v = _mm256_fmadd_ps(_mm256_loadu_ps(u + (3 + 3 * c) * L), cx, v);
            v = _mm256_fmadd_ps(_mm256_loadu_ps(u + (4 + 3 * c) * L), cy, v);
            v = _mm256_fmadd_ps(_mm256_loadu_ps(u + (5 + 3 * c) * L), cz, v);
            v = _mm256_mul_ps(w, v);
            _mm256_storeu_ps(f + c * L, v);
            m2 = _mm256_fmadd_ps(v, v, m2);
        }
        vmax = _mm256_max_ps(vmax, m2);
        vbad = _mm256_or_ps(vbad, _mm256_cmp_ps(m2, big, _CMP_NLT_UQ)); /* NaN or huge */
    }
    float mx[8];
    _mm256_storeu_ps(mx, vmax);
    float fmax2 = 0.0f;
    for (int l = 0; l < 8; l++)
        fmax2 = mx[l] > fmax2 ? mx[l] : fmax2;
    return _mm256_movemask_ps(vbad) ? NAN : fmax2;
}
#endif

/* f_i = w_i L_i d_i for every moving vertex (eq. 3.32 as corrected by
 * DESIGN §4), into s->blk_f. Returns max |f_i|² (NaN when an input is not
 * finite). */
double volume__field_pass(volume_state_t *s, const float *pos)
{
#if defined(__x86_64__) && defined(__GNUC__)
    if (s->use_avx2)
        return field_blocks_avx2(s, pos);
#endif
    return field_blocks_portable(s, pos);
}

/* Sums over the faces of the exact expansion of eq. 3.29, 6 × (thesis
 * eq. 3.30): (a + λfa)·((b + λfb) × (c + λfc)) =
 *   a·(b×c) + λ[fa·(b×c) + a·m] + λ²[a·(fb×fc) + fa·m] + λ³ fa·(fb×fc),
 * with m = b×fc + fb×c. out[0..3] = λ³, λ², λ, 1 coefficients; faces
 * [t0, t1). */
static void face_sums_portable(const volume_state_t *s, const float *pos, uint32_t t0, uint32_t t1,
                               double out[4])
{
    const size_t m = s->face_count, L = VOLUME_LANES;
    const int32_t *A = s->corner, *B = A + m, *C = B + m, *FA = C + m, *FB = FA + m, *FC = FB + m;
    const double ox = s->mesh->origin[0], oy = s->mesh->origin[1], oz = s->mesh->origin[2];
    const float *F = s->blk_f;
    double k0 = 0.0, k1 = 0.0, k2 = 0.0, k3 = 0.0;
    for (uint32_t t = t0; t < t1; t++) {
        const float *pa = pos + A[t], *pb = pos + B[t], *pc = pos + C[t];
        const float *ga = F + FA[t], *gb = F + FB[t], *gc = F + FC[t];
        double ax = pa[0] - ox, ay = pa[1] - oy, az = pa[2] - oz;
        double bx = pb[0] - ox, by = pb[1] - oy, bz = pb[2] - oz;
        double cx = pc[0] - ox, cy = pc[1] - oy, cz = pc[2] - oz;
        double fax = ga[0], fay = ga[L], faz = ga[2 * L];
        double fbx = gb[0], fby = gb[L], fbz = gb[2 * L];
        double fcx = gc[0], fcy = gc[L], fcz = gc[2 * L];
        double bcx = by * cz - bz * cy, bcy = bz * cx - bx * cz, bcz = bx * cy - by * cx;
        double ffx = fby * fcz - fbz * fcy, ffy = fbz * fcx - fbx * fcz;
        double ffz = fbx * fcy - fby * fcx;
        double mx = by * fcz - bz * fcy + fby * cz - fbz * cy;
        double my = bz * fcx - bx * fcz + fbz * cx - fbx * cz;
        double mz = bx * fcy - by * fcx + fbx * cy - fby * cx;
        k3 += ax * bcx + ay * bcy + az * bcz;
        k2 += fax * bcx + fay * bcy + faz * bcz + ax * mx + ay * my + az * mz;
        k1 += ax * ffx + ay * ffy + az * ffz + fax * mx + fay * my + faz * mz;
        k0 += fax * ffx + fay * ffy + faz * ffz;
    }
    out[0] = k0, out[1] = k1, out[2] = k2, out[3] = k3;
}

#if defined(__x86_64__) && defined(__GNUC__)
/* Gathers one coordinate of four corners (float) as doubles about `o`. */
__attribute__((target("avx2,fma"))) static inline __m256d gather4(const float *base, __m128i idx,
                                                                  __m256d o)
{
    return _mm256_sub_pd(_mm256_cvtps_pd(_mm_i32gather_ps(base, idx, 4)), o);
}

/* Four faces at a time: the corners' positions and fields come by gathers
 * and are widened to double (the same values as the portable loop), the
 * products in double with FMA. Returns the first face it did not do. */
__attribute__((target("avx2,fma"))) static uint32_t face_sums_avx2(const volume_state_t *s,
                                                                   const float *pos, double out[4])
{
    const size_t m = s->face_count, L = VOLUME_LANES;
    const int32_t *A = s->corner, *B = A + m, *C = B + m, *FA = C + m, *FB = FA + m, *FC = FB + m;
    const __m256d ox = _mm256_set1_pd(s->mesh->origin[0]), oy = _mm256_set1_pd(s->mesh->origin[1]),
                  oz = _mm256_set1_pd(s->mesh->origin[2]), zero = _mm256_setzero_pd();
    const float *F = s->blk_f;
    __m256d k0 = zero, k1 = zero, k2 = zero, k3 = zero;
    uint32_t t = 0;
    for (; t + 4 <= m; t += 4) {
        __m128i b = _mm_loadu_si128((const __m128i *)(B + t));
        __m128i c = _mm_loadu_si128((const __m128i *)(C + t));
        __m128i gb = _mm_loadu_si128((const __m128i *)(FB + t));
        __m128i gc = _mm_loadu_si128((const __m128i *)(FC + t));
        __m256d bx = gather4(pos, b, ox), by = gather4(pos + 1, b, oy);
        __m256d bz = gather4(pos + 2, b, oz), cx = gather4(pos, c, ox);
        __m256d cy = gather4(pos + 1, c, oy), cz = gather4(pos + 2, c, oz);
        __m256d fbx = gather4(F, gb, zero), fby = gather4(F + L, gb, zero),
                fbz = gather4(F + 2 * L, gb, zero);
        __m256d fcx = gather4(F, gc, zero), fcy = gather4(F + L, gc, zero),
                fcz = gather4(F + 2 * L, gc, zero);
        /* b×c, fb×fc, m = b×fc + fb×c */
        __m256d bcx = _mm256_fmsub_pd(by, cz, _mm256_mul_pd(bz, cy));
        __m256d bcy = _mm256_fmsub_pd(bz, cx, _mm256_mul_pd(bx, cz));
        __m256d bcz = _mm256_fmsub_pd(bx, cy, _mm256_mul_pd(by, cx));
        __m256d ffx = _mm256_fmsub_pd(fby, fcz, _mm256_mul_pd(fbz, fcy));
        __m256d ffy = _mm256_fmsub_pd(fbz, fcx, _mm256_mul_pd(fbx, fcz));
        __m256d ffz = _mm256_fmsub_pd(fbx, fcy, _mm256_mul_pd(fby, fcx));
        __m256d mx = _mm256_add_pd(_mm256_fmsub_pd(by, fcz, _mm256_mul_pd(bz, fcy)),
                                   _mm256_fmsub_pd(fby, cz, _mm256_mul_pd(fbz, cy)));
        __m256d my = _mm256_add_pd(_mm256_fmsub_pd(bz, fcx, _mm256_mul_pd(bx, fcz)),
                                   _mm256_fmsub_pd(fbz, cx, _mm256_mul_pd(fbx, cz)));
        __m256d mz = _mm256_add_pd(_mm256_fmsub_pd(bx, fcy, _mm256_mul_pd(by, fcx)),
                                   _mm256_fmsub_pd(fbx, cy, _mm256_mul_pd(fby, cx)));
        __m128i a = _mm_loadu_si128((const __m128i *)(A + t));
        __m128i ga = _mm_loadu_si128((const __m128i *)(FA + t));
        __m256d ax = gather4(pos, a, ox), ay = gather4(pos + 1, a, oy);
        __m256d az = gather4(pos + 2, a, oz);
        __m256d fax = gather4(F, ga, zero), fay = gather4(F + L, ga, zero),
                faz = gather4(F + 2 * L, ga, zero);
        k3 = _mm256_fmadd_pd(ax, bcx, _mm256_fmadd_pd(ay, bcy, _mm256_fmadd_pd(az, bcz, k3)));
        k2 = _mm256_fmadd_pd(fax, bcx, _mm256_fmadd_pd(fay, bcy, _mm256_fmadd_pd(faz, bcz, k2)));
        k2 = _mm256_fmadd_pd(ax, mx, _mm256_fmadd_pd(ay, my, _mm256_fmadd_pd(az, mz, k2)));
        k1 = _mm256_fmadd_pd(ax, ffx, _mm256_fmadd_pd(ay, ffy, _mm256_fmadd_pd(az, ffz, k1)));
        k1 = _mm256_fmadd_pd(fax, mx, _mm256_fmadd_pd(fay, my, _mm256_fmadd_pd(faz, mz, k1)));
        k0 = _mm256_fmadd_pd(fax, ffx, _mm256_fmadd_pd(fay, ffy, _mm256_fmadd_pd(faz, ffz, k0)));
    }
    double l[4][4];
    _mm256_storeu_pd(l[0], k0);
    _mm256_storeu_pd(l[1], k1);
    _mm256_storeu_pd(l[2], k2);
    _mm256_storeu_pd(l[3], k3);
    for (int j = 0; j < 4; j++)
        out[j] = (l[j][0] + l[j][1]) + (l[j][2] + l[j][3]);
    return t;
}
#endif

void volume__face_pass(const volume_state_t *s, const float *pos, double out[4])
{
#if defined(__x86_64__) && defined(__GNUC__)
    if (s->use_avx2) {
        double tail[4];
        uint32_t t = face_sums_avx2(s, pos, out);
        face_sums_portable(s, pos, t, s->face_count, tail);
        for (int j = 0; j < 4; j++)
            out[j] += tail[j];
        return;
    }
#endif
    face_sums_portable(s, pos, 0, s->face_count, out);
}
