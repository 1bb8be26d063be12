// Small dense linear algebra for the fitted bases (zh.c, sg.c), double precision, row-major n x n or m x n.
//   lsq_cholesky_solve  symmetric positive definite A x = b (A overwritten by its factor); false if A is not SPD
//   lsq_solve           the least-squares solution of A x ~ b (m x n): the normal equations A^T A x = A^T b when
//                       n <= m, the minimum-norm x = A^T (A A^T)^-1 b when n > m; a rank-deficient system gets a
//                       ridge of 1e-13 trace / n on the small Gram matrix (the solution then is the ridge one)
//   lsq_nnls_gram       min ||A x - f||^2 subject to x >= 0 given G = A^T A and c = A^T f only (n x n): Lawson &
//                       Hanson 1974 ("Solving Least Squares Problems", ch. 23, algorithm NNLS), its active-set
//                       steps written on the normal equations (as Bro & de Jong 1997 do): the passive set P grows by
//                       the index of the largest gradient w = c - G x, the subproblem G_PP z = c_P is solved, and
//                       when z leaves the feasible region the step goes to the boundary and drops the indices that
//                       reached zero. Stops when max w over the active set <= tol (1e-12 max |c| by default: tol
//                       <= 0) or after 3n outer steps. Returns the outer steps taken.
//   lsq_sym_eigen       eigenvalues of a symmetric matrix by cyclic Jacobi rotations (ascending)
#pragma once
#include <stdbool.h>

bool lsq_cholesky_solve(double *a, int n, double *b);
void lsq_solve(const double *a, int m, int n, const double *b, double *x);
int lsq_nnls_gram(const double *g, const double *c, int n, double tol, double *x);
void lsq_sym_eigen(const double *a, int n, double *eig);
