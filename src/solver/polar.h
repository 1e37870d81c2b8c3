/* 3×3 signed SVD and closest rotation (polar decomposition): pure, for the ARAP local step. */
#ifndef MT_SOLVER_POLAR_H
#define MT_SOLVER_POLAR_H

/* Matrices are 3×3 doubles, column-major (element (r, c) at m[3 * c + r]),
 * like every matrix in morphtable (STYLE 9).
 *
 * Method (McAdams et al. 2011, "Computing the singular value decomposition of
 * 3×3 matrices with minimal branching and elementary floating point
 * operations", done in double with exact Givens angles): one-sided Jacobi
 * (Hestenes) orthogonalises the columns of B = M V by plane rotations of V,
 * the columns are sorted by decreasing norm (a swap negates one column so V
 * stays a rotation), and a Givens QR of B gives U (a rotation) and the signed
 * singular values. Working on M itself rather than on MᵀM keeps the small
 * singular values accurate (squaring M would lose half the digits), and the
 * Givens QR is well defined when columns vanish, so rank-deficient and zero
 * matrices need no special case. No allocation; thread-safe.
 *
 * polar3_rotation, the ARAP hot path, first tries the scaled Newton
 * iteration X ← (ζX + ζ⁻¹X⁻ᵀ)/2 (Higham 1986), which needs only cross
 * products and one division per step and converges quadratically, started
 * from X = M + cof(M)/|M|_F: same rotation, but non-singular with det > 0 for
 * flat (rank-2) covariances and mild reflections (see polar.c). Matrices that
 * stay badly conditioned (X's det below POLAR3_NEWTON_MIN_DET times the cube
 * of its RMS singular value: rank 1, strong reflections, near-ties) and the
 * rare non-converged case take the SVD path. On ARAP-like cells Newton
 * takes at most 5 steps (tests/test_polar.c); the time per ARAP iteration,
 * local step included, is in `morphtable bench deform`. */

/* Signed SVD: M = U diag(s) Vᵀ with U and V rotations (orthonormal, det +1)
 * and s[0] >= s[1] >= |s[2]|; s[2] < 0 exactly when det M < 0 (the reflection
 * is put on the smallest singular direction, as Sorkine & Alexa 2007 do).
 * Returns the number of Jacobi sweeps used (1..POLAR3_MAX_SWEEPS), or -1 when
 * M has a non-finite entry: then U = V = I and s = 0. */
int polar3_svd(const double m[9], double u[9], double s[3], double v[9]);

/* The rotation closest to M, R = argmax over SO(3) of tr(Rᵀ M) = U Vᵀ, and
 * optionally (s_out may be NULL) the symmetric factor S = Rᵀ M (symmetrised),
 * so that M = R S. S is positive semi-definite when det M >= 0; when
 * det M < 0 it has one negative eigenvalue, -σ_min: no rotation turns a
 * reflection into a stretch (the polar factor proper would be a reflection).
 * When M is rank-deficient the rotation is not unique and one of the
 * maximisers is returned; callers that need a particular one add a small
 * multiple of their preferred rotation to M (arap.c does). Returns the
 * iterations used (Newton steps or Jacobi sweeps, >= 1), or -1 for a
 * non-finite M: then R = I and S = 0. */
int polar3_rotation(const double m[9], double r[9], double s_out[9]);

#define POLAR3_MAX_SWEEPS 12
#define POLAR3_MAX_NEWTON 16
#define POLAR3_NEWTON_MIN_DET 1e-6

#endif
