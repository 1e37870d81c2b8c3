/* Simplicial numeric LLᵀ on plain arrays: sparse.c's own factorisation on CHOLMOD's analysis. */
#include "solver/sparse_numeric.h"

#include <math.h>

/* One count and one scatter, the columns of A visited in the new order:
 * the entries of C(:, c) that lie above the diagonal in A(P, P)'s own
 * lower triangle come first, rows ascending (from the columns before c),
 * then those of A(:, perm[c]) reflected, in A's order. This is the order
 * cholmod_ptranspose gives CHOLMOD's rowfac, and the up-looking
 * factorisation's sums depend on it (the reach is pushed in this order):
 * with it the factor is CHOLMOD's to the bit. */
void sparse_numeric_permute_upper(int n, const int *Ap, const int *Ai, const double *Ax,
                                  const int *perm, const int *pinv, int *Cp, int *Ci, double *Cx,
                                  int *work)
{
    for (int j = 0; j < n; j++)
        work[j] = 0;
    for (int c = 0; c < n; c++) {
        int J = pinv[c];
        for (int p = Ap[c]; p < Ap[c + 1]; p++) {
            int r = Ai[p];
            if (r < c)
                continue;
            int I = pinv[r];
            work[I > J ? I : J]++;
        }
    }
    Cp[0] = 0;
    for (int j = 0; j < n; j++) {
        Cp[j + 1] = Cp[j] + work[j];
        work[j] = Cp[j];
    }
    for (int J = 0; J < n; J++) {
        int c = perm[J];
        for (int p = Ap[c]; p < Ap[c + 1]; p++) {
            int r = Ai[p];
            if (r < c)
                continue;
            int I = pinv[r];
            int q = work[I > J ? I : J]++;
            Ci[q] = I < J ? I : J;
            Cx[q] = Ax[p];
        }
    }
}

/* Liu's algorithm with path compression through `ancestor` (Davis, Direct
 * Methods for Sparse Linear Systems, §4.1). */
void sparse_numeric_etree(int n, const int *Cp, const int *Ci, int *parent, int *ancestor)
{
    for (int k = 0; k < n; k++) {
        parent[k] = -1;
        ancestor[k] = -1;
        for (int p = Cp[k]; p < Cp[k + 1]; p++) {
            for (int i = Ci[p]; i != -1 && i < k;) {
                int next = ancestor[i];
                ancestor[i] = k;
                if (next == -1)
                    parent[i] = k;
                i = next;
            }
        }
    }
}

/* Row k of L is the solve L(0:k-1, 0:k-1) l = C(0:k-1, k), its pattern the
 * reach of C(:, k) in the elimination tree (Davis §4.2, the up-looking
 * Cholesky): each path walked up to a node already marked, pushed so that
 * the stack lists the pattern in topological order. The entries of row k
 * are then appended to their columns, so that each column's rows stay
 * ascending. The arithmetic is CHOLMOD's rowfac's for LLᵀ (l_kj = x_j / L_jj,
 * then x -= L(:, j) l_kj, d -= l_kj²) in the same order. */
int sparse_numeric_factor(int n, const int *Cp, const int *Ci, const double *Cx,
                          const int *parent, const int *Lp, int *restrict Li,
                          double *restrict Lx, int *restrict Lnz, double *restrict x,
                          int *restrict flag, int *restrict stack)
{
    for (int k = 0; k < n; k++)
        flag[k] = -1;
    for (int k = 0; k < n; k++) {
        int top = n;
        flag[k] = k;
        for (int p = Cp[k]; p < Cp[k + 1]; p++) {
            int i = Ci[p];
            x[i] = Cx[p];
            int len = 0;
            for (; flag[i] != k; i = parent[i]) {
                stack[len++] = i;
                flag[i] = k;
            }
            while (len > 0)
                stack[--top] = stack[--len];
        }
        double dk = x[k];
        x[k] = 0.0;
        for (int s = top; s < n; s++) {
            int j = stack[s];
            int p = Lp[j], e = p + Lnz[j];
            double lkj = x[j] / Lx[p];
            x[j] = 0.0;
            /* x -= L(j+1:k-1, j) l_kj: the scatter is the flops; four rows
             * a step, their indices and products loaded before the stores
             * (the rows of a column are distinct, so the order of the four
             * updates changes no sum). */
            const int *ri = Li + p + 1, *re = Li + e;
            const double *rx = Lx + p + 1;
            for (; re - ri >= 4; ri += 4, rx += 4) {
                int a = ri[0], b = ri[1], c = ri[2], d = ri[3];
                double ya = rx[0] * lkj, yb = rx[1] * lkj, yc = rx[2] * lkj, yd = rx[3] * lkj;
                x[a] -= ya;
                x[b] -= yb;
                x[c] -= yc;
                x[d] -= yd;
            }
            for (; ri < re; ri++, rx++)
                x[*ri] -= *rx * lkj;
            dk -= lkj * lkj;
            if (e >= Lp[j + 1])
                return -1; /* more than the analysis counted: not its pattern */
            Li[e] = k;
            Lx[e] = lkj;
            Lnz[j]++;
        }
        if (!(dk > 0.0))
            return k;
        Li[Lp[k]] = k;
        Lx[Lp[k]] = sqrt(dk);
        Lnz[k] = 1;
    }
    return n;
}
