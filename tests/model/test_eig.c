/*
 * test_eig.c: the small eigenvalue routine of the accuracy guard (model/eig.c). Each
 * matrix is built as V D V^-1 from known eigenvalues (real ones and complex pairs, spread
 * over six decades like a valve, a muscle pressure and an integrator) with a random,
 * well-conditioned V, so the test knows the answer; plus the identities sum = trace,
 * exact triangular and 2 x 2 cases, a defective (Jordan) block, and the refusals.
 */
#include "model_internal.h"
#include "pf_random.h"
#include "../pf_test.h"

#include <complex.h>
#include <math.h>

/* Solve V X = B for X (n x n, Gaussian elimination with partial pivoting; B overwritten). */
static void solve_right(int n, double *V, double *B) {
  for (int k = 0; k < n; k++) {
    int p = k;
    for (int i = k + 1; i < n; i++)
      if (fabs(V[i * n + k]) > fabs(V[p * n + k])) p = i;
    for (int j = 0; j < n; j++) {
      double t = V[k * n + j]; V[k * n + j] = V[p * n + j]; V[p * n + j] = t;
      t = B[k * n + j]; B[k * n + j] = B[p * n + j]; B[p * n + j] = t;
    }
    for (int i = k + 1; i < n; i++) {
      const double l = V[i * n + k] / V[k * n + k];
      for (int j = 0; j < n; j++) { V[i * n + j] -= l * V[k * n + j]; B[i * n + j] -= l * B[k * n + j]; }
    }
  }
  for (int k = n - 1; k >= 0; k--)
    for (int j = 0; j < n; j++) {
      double s = B[k * n + j];
      for (int i = k + 1; i < n; i++) s -= V[k * n + i] * B[i * n + j];
      B[k * n + j] = s / V[k * n + k];
    }
}

/* Every expected eigenvalue is matched by a computed one within tol relative to its own
 * modulus (plus abs), each used once. */
static int match(int n, const double complex *want, const double *wr, const double *wi, double tol,
                 double abs_tol) {
  int used[PF_EIG_MAX] = {0};
  for (int i = 0; i < n; i++) {
    int best = -1;
    double bd = INFINITY;
    for (int j = 0; j < n; j++) {
      if (used[j]) continue;
      const double d = cabs(want[i] - (wr[j] + I * wi[j]));
      if (d < bd) { bd = d; best = j; }
    }
    if (best < 0 || !(bd <= tol * cabs(want[i]) + abs_tol)) {
      fprintf(stderr, "eigenvalue %g%+gi: nearest %g%+gi (off %g)\n", creal(want[i]), cimag(want[i]),
              best < 0 ? NAN : wr[best], best < 0 ? NAN : wi[best], bd);
      return 0;
    }
    used[best] = 1;
  }
  return 1;
}

/* A = V D V^-1 with D block diagonal (a complex pair x +- iy as [x y; -y x]). */
static void build(int n, const double complex *lam, pf_rng *r, double *A) {
  double V[PF_EIG_MAX * PF_EIG_MAX], D[PF_EIG_MAX * PF_EIG_MAX] = {0}, VD[PF_EIG_MAX * PF_EIG_MAX];
  for (int i = 0; i < n * n; i++) V[i] = 2 * pf_rng_uniform(r) - 1;
  for (int i = 0; i < n; i++) V[i * n + i] += 3.0; /* well conditioned */
  for (int i = 0; i < n; i++) {
    if (cimag(lam[i]) != 0.0) {
      D[i * n + i] = D[(i + 1) * n + i + 1] = creal(lam[i]);
      D[i * n + i + 1] = cimag(lam[i]);
      D[(i + 1) * n + i] = -cimag(lam[i]);
      i++;
    } else {
      D[i * n + i] = creal(lam[i]);
    }
  }
  for (int i = 0; i < n; i++)
    for (int j = 0; j < n; j++) {
      double s = 0.0;
      for (int k = 0; k < n; k++) s += V[i * n + k] * D[k * n + j];
      VD[i * n + j] = s;
    }
  /* A = VD V^-1  <=>  A^T = V^-T (VD)^T: solve V^T A^T = (VD)^T */
  double Vt[PF_EIG_MAX * PF_EIG_MAX], At[PF_EIG_MAX * PF_EIG_MAX];
  for (int i = 0; i < n; i++)
    for (int j = 0; j < n; j++) { Vt[i * n + j] = V[j * n + i]; At[i * n + j] = VD[j * n + i]; }
  solve_right(n, Vt, At);
  for (int i = 0; i < n; i++)
    for (int j = 0; j < n; j++) A[i * n + j] = At[j * n + i];
}

int main(void) {
  pf_rng r = {0x2545F4914F6CDD1DULL};
  /* the guard's kinds of spectra: valve, pressure, controller modes, an integrator */
  const double complex sets[][5] = {
      {-462, -409, -200, -42.4, -0.1},
      {-760, -118 + 275 * I, -118 - 275 * I, -42, -3},
      {-2e4, -5 + 900 * I, -5 - 900 * I, -0.5 + 2 * I, -0.5 - 2 * I},
      {-1e5, -1e3, -1e1, -1e-1, 0.0},
      {2.0 + 1e3 * I, 2.0 - 1e3 * I, -7, -7.5, -8},
  };
  double worst = 0.0;
  for (size_t s = 0; s < sizeof sets / sizeof sets[0]; s++)
    for (int rep = 0; rep < 20; rep++) {
      double A[25], B[25], wr[5], wi[5];
      build(5, sets[s], &r, A);
      memcpy(B, A, sizeof A);
      CHECK(pf__eig_small(A, 5, wr, wi) == 0);
      CHECK(match(5, sets[s], wr, wi, 1e-8, 1e-9 * cabs(sets[s][0])));
      double tr = 0.0, sum = 0.0, im = 0.0;
      for (int i = 0; i < 5; i++) { tr += B[i * 5 + i]; sum += wr[i]; im += wi[i]; }
      worst = fmax(worst, fabs(tr - sum) / cabs(sets[s][0]));
      CHECK(fabs(im) <= 1e-9 * cabs(sets[s][0])); /* pairs come conjugate */
      for (int i = 0; i < 5; i++) /* pairs adjacent, positive part first */
        if (wi[i] > 0.0) CHECK(i + 1 < 5 && wi[i + 1] == -wi[i] && wr[i + 1] == wr[i]);
    }
  CHECK(worst <= 1e-12);

  /* every size 1..5, random spectra */
  for (int n = 1; n <= 5; n++)
    for (int rep = 0; rep < 50; rep++) {
      double complex lam[5];
      for (int i = 0; i < n; i++) {
        const double mag = pow(10.0, 4 * pf_rng_uniform(&r) - 1);
        if (i + 1 < n && pf_rng_uniform(&r) < 0.4) {
          const double re = -mag * pf_rng_uniform(&r), imv = mag * (0.1 + pf_rng_uniform(&r));
          lam[i] = re + I * imv;
          lam[i + 1] = re - I * imv;
          i++;
        } else {
          lam[i] = -mag;
        }
      }
      double A[25], wr[5], wi[5];
      build(n, lam, &r, A);
      CHECK(pf__eig_small(A, n, wr, wi) == 0);
      CHECK(match(n, lam, wr, wi, 1e-7, 1e-10));
    }

  /* exact cases: triangular (its diagonal), a 2 x 2 rotation, a Jordan block */
  {
    double A[9] = {-3, 5, 7, 0, -1e4, 2, 0, 0, 0.25}, wr[3], wi[3];
    const double complex want[3] = {-3, -1e4, 0.25};
    CHECK(pf__eig_small(A, 3, wr, wi) == 0 && match(3, want, wr, wi, 1e-14, 0));
    double R[4] = {-2, 3, -3, -2};
    const double complex w2[2] = {-2 + 3 * I, -2 - 3 * I};
    CHECK(pf__eig_small(R, 2, wr, wi) == 0 && match(2, w2, wr, wi, 1e-15, 0));
    double Jd[9] = {-5, 1, 0, 0, -5, 1, 0, 0, -5};
    const double complex w3[3] = {-5, -5, -5};
    CHECK(pf__eig_small(Jd, 3, wr, wi) == 0 && match(3, w3, wr, wi, 1e-4, 0)); /* defective: eps^(1/3) */
    double Z[4] = {0, 0, 0, 0};
    const double complex w0[2] = {0, 0};
    CHECK(pf__eig_small(Z, 2, wr, wi) == 0 && match(2, w0, wr, wi, 0, 0));
  }
  /* refusals: size, non-finite entries */
  {
    double A[4] = {1, NAN, 0, 1}, wr[2], wi[2];
    CHECK(pf__eig_small(A, 2, wr, wi) == -1);
    double B[4] = {1, 0, INFINITY, 1};
    CHECK(pf__eig_small(B, 2, wr, wi) == -1);
    CHECK(pf__eig_small(B, 0, wr, wi) == -1);
    CHECK(pf__eig_small(B, PF_EIG_MAX + 1, wr, wi) == -1);
  }
  PF_TEST_END();
}
