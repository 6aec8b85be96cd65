/*
 * eig.c: eigenvalues of a small dense real matrix (the accuracy guard's linearised closed
 * loop, at most 5 x 5; guard.c). Balancing by exact powers of two, reduction to upper
 * Hessenberg form by Householder reflections, then the implicit double-shift (Francis) QR
 * iteration on the active window with deflation, as described in Golub and Van Loan,
 * "Matrix Computations", sections 7.4-7.5. Only eigenvalues are computed, so every
 * similarity is applied to the active window alone.
 *
 * Written here rather than called from GSL: gsl_eigen_nonsymm reports a failure to
 * converge through GSL's error handler, which aborts in a host that never turned it off,
 * and library code never aborts (tests/reliability/test_gsl_handler.c). No allocation;
 * the matrix is overwritten.
 */
#include "model_internal.h"

#include <float.h>
#include <math.h>

#define H_(i, j) a[(i) * n + (j)]

/* Diagonal similarity by powers of two (no rounding) that brings each row's and column's
 * off-diagonal 1-norms together, so that modes of very different speeds (a valve at
 * 1e2-1e5 1/s, an integrator at 1e-1 1/s) keep their digits. */
static void eig_balance(double *a, int n) {
  for (int sweep = 0; sweep < 32; sweep++) {
    int changed = 0;
    for (int i = 0; i < n; i++) {
      double row = 0.0, col = 0.0;
      for (int j = 0; j < n; j++)
        if (j != i) {
          row += fabs(H_(i, j));
          col += fabs(H_(j, i));
        }
      if (row == 0.0 || col == 0.0) continue;
      int e;
      frexp(sqrt(row / col), &e); /* sqrt(row/col) in [2^(e-1), 2^e) */
      if (e == 0 || e == 1) continue; /* within a factor of 2: leave it */
      const int k = e - 1;
      /* row i times 2^-k, column i times 2^k: row and column norms meet near sqrt(row col) */
      for (int j = 0; j < n; j++) H_(i, j) = ldexp(H_(i, j), -k);
      for (int j = 0; j < n; j++) H_(j, i) = ldexp(H_(j, i), k);
      changed = 1;
    }
    if (!changed) break;
  }
}

/* The Householder vector v (v[0] = 1 implied by scaling) and beta = 2 / v'v of the
 * reflection that maps x (length m <= 3) onto a multiple of e1. Returns 0 when x is
 * already a multiple of e1 (no reflection needed). */
static int house(const double *x, int m, double *v, double *beta) {
  double s = 0.0;
  for (int i = 1; i < m; i++) s += x[i] * x[i];
  if (s == 0.0) return 0;
  const double nrm = sqrt(x[0] * x[0] + s);
  v[0] = x[0] >= 0.0 ? x[0] + nrm : x[0] - nrm; /* no cancellation */
  for (int i = 1; i < m; i++) v[i] = x[i];
  *beta = 2.0 / (v[0] * v[0] + s);
  return 1;
}

/* a := P a P with P = I - beta v v' acting on rows/columns r0..r0+m-1, restricted to the
 * window lo..hi. */
static void reflect(double *a, int n, int r0, int m, const double *v, double beta, int lo, int hi) {
  for (int j = lo; j <= hi; j++) { /* from the left */
    double d = 0.0;
    for (int i = 0; i < m; i++) d += v[i] * H_(r0 + i, j);
    d *= beta;
    for (int i = 0; i < m; i++) H_(r0 + i, j) -= d * v[i];
  }
  for (int i = lo; i <= hi; i++) { /* from the right */
    double d = 0.0;
    for (int j = 0; j < m; j++) d += H_(i, r0 + j) * v[j];
    d *= beta;
    for (int j = 0; j < m; j++) H_(i, r0 + j) -= d * v[j];
  }
}

/* Upper Hessenberg form by Householder similarities (the entries below the subdiagonal
 * are set to 0 exactly). */
static void eig_hessenberg(double *a, int n) {
  for (int k = 0; k + 2 < n; k++) {
    double x[8], v[8], beta;
    const int m = n - k - 1;
    for (int i = 0; i < m; i++) x[i] = H_(k + 1 + i, k);
    if (!house(x, m, v, &beta)) continue;
    reflect(a, n, k + 1, m, v, beta, 0, n - 1);
    for (int i = k + 2; i < n; i++) H_(i, k) = 0.0;
  }
}

/* The eigenvalues of the 2 x 2 block [p q; r s]. */
static void eig2(double p, double q, double r, double s, double *wr, double *wi) {
  const double half = 0.5 * (p - s), disc = half * half + q * r, mid = 0.5 * (p + s);
  if (disc >= 0.0) {
    const double root = sqrt(disc);
    /* the larger root without cancellation, the other from the determinant */
    const double big = mid + (mid >= 0.0 ? root : -root);
    wr[0] = big;
    wr[1] = big != 0.0 ? (p * s - q * r) / big : mid - root;
    wi[0] = wi[1] = 0.0;
  } else {
    wr[0] = wr[1] = mid;
    wi[0] = sqrt(-disc);
    wi[1] = -wi[0];
  }
}

/* One implicit double-shift QR sweep on the unreduced window lo..hi (hi - lo >= 2). The
 * shifts are the trailing 2 x 2 block's eigenvalues (its trace tr and determinant det), or
 * an ad-hoc pair on the exceptional sweeps that break a cycle. */
static void francis(double *a, int n, int lo, int hi, int exceptional) {
  double tr, det;
  if (exceptional) {
    const double mu = H_(hi, hi) + 0.75 * fabs(H_(hi, hi - 1)) + fabs(H_(hi - 1, hi - 2));
    tr = 2.0 * mu;
    det = mu * mu;
  } else {
    tr = H_(hi - 1, hi - 1) + H_(hi, hi);
    det = H_(hi - 1, hi - 1) * H_(hi, hi) - H_(hi - 1, hi) * H_(hi, hi - 1);
  }
  /* first column of (H - mu1)(H - mu2) */
  double x[3] = {H_(lo, lo) * H_(lo, lo) + H_(lo, lo + 1) * H_(lo + 1, lo) - tr * H_(lo, lo) + det,
                 H_(lo + 1, lo) * (H_(lo, lo) + H_(lo + 1, lo + 1) - tr),
                 H_(lo + 1, lo) * H_(lo + 2, lo + 1)};
  for (int k = lo; k <= hi - 1; k++) {
    const int m = k <= hi - 2 ? 3 : 2; /* the last reflection is 2 x 2 */
    double v[3], beta;
    if (house(x, m, v, &beta)) {
      reflect(a, n, k, m, v, beta, lo, hi);
      /* chase the bulge: the entries the reflection filled below the subdiagonal are 0 */
      if (k > lo)
        for (int i = 1; i < m; i++) H_(k + i, k - 1) = 0.0;
    }
    if (k + 1 <= hi - 1) {
      x[0] = H_(k + 1, k);
      x[1] = H_(k + 2, k);
      x[2] = k + 3 <= hi ? H_(k + 3, k) : 0.0;
    }
  }
}

int pf__eig_small(double *a, int n, double *wr, double *wi) {
  if (n < 1 || n > PF_EIG_MAX) return -1;
  for (int i = 0; i < n * n; i++)
    if (!isfinite(a[i])) return -1;
  eig_balance(a, n);
  eig_hessenberg(a, n);
  double norm = 0.0;
  for (int i = 0; i < n * n; i++) norm = fmax(norm, fabs(a[i]));
  int hi = n - 1, iter = 0;
  while (hi >= 0) {
    int lo = hi; /* the window: the trailing unreduced block ending at hi */
    while (lo > 0) {
      double s = fabs(H_(lo - 1, lo - 1)) + fabs(H_(lo, lo));
      if (s == 0.0) s = norm;
      if (fabs(H_(lo, lo - 1)) <= DBL_EPSILON * s) {
        H_(lo, lo - 1) = 0.0;
        break;
      }
      lo--;
    }
    if (lo == hi) {
      wr[hi] = H_(hi, hi);
      wi[hi] = 0.0;
      hi--;
      iter = 0;
    } else if (lo == hi - 1) {
      eig2(H_(hi - 1, hi - 1), H_(hi - 1, hi), H_(hi, hi - 1), H_(hi, hi), wr + hi - 1, wi + hi - 1);
      hi -= 2;
      iter = 0;
    } else {
      if (++iter > 30 * n) return -1;
      francis(a, n, lo, hi, iter % 10 == 0);
    }
  }
  return 0;
}
