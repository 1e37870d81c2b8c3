/* Simplicial numeric LLᵀ on plain arrays, for sparse.c (internal; no CHOLMOD here). */
#ifndef MT_SOLVER_SPARSE_NUMERIC_H
#define MT_SOLVER_SPARSE_NUMERIC_H

#include <stddef.h>

/* C = the upper triangle of A(P, P) as CSC, from A's lower triangle
 * (lower CSC Ap/Ai/Ax; entries above the diagonal are ignored, as CHOLMOD
 * ignores them in a lower-stored matrix). perm[k] is the row of A at
 * position k; pinv its inverse. Cp: n+1; Ci, Cx: Ap[n]; work: n ints. */
void sparse_numeric_permute_upper(int n, const int *Ap, const int *Ai, const double *Ax,
                                  const int *perm, const int *pinv, int *Cp, int *Ci, double *Cx,
                                  int *work);

/* The elimination tree of C (upper CSC): parent[k], -1 at a root. work: n ints. */
void sparse_numeric_etree(int n, const int *Cp, const int *Ci, int *parent, int *work);

/* Up-looking LLᵀ = C into CHOLMOD's simplicial layout (column j at Lp[j]:
 * the diagonal first, then rows ascending; Lnz[j] entries; column j's
 * room ends at Lp[j + 1]). x: n doubles, all zero (left zero); flag,
 * stack: n ints. Returns n; the first column whose pivot is not positive;
 * or -1 when a column outgrows its room (not the analysed pattern). L is
 * partial on either failure. */
int sparse_numeric_factor(int n, const int *Cp, const int *Ci, const double *Cx,
                          const int *parent, const int *Lp, int *Li, double *Lx, int *Lnz,
                          double *x, int *flag, int *stack);

#endif
