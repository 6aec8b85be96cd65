/*
 * test_workspace.c: a reused pf_sim gives exactly what a fresh one gives. The workspace
 * caches the per-sample geometry across simulations; this test changes every entry of
 * the parameter table in turn (a small step that keeps the set valid, or the next word
 * of an option) and checks, for a workspace that has just simulated the nominal model,
 * that simulating the changed model is bit-identical (every trace column, the statistics,
 * or the same error) to a fresh workspace, and that going back to the nominal model
 * reproduces the first nominal run bit for bit, also after a linkage whose cache refill
 * fails half-way (it assembles only part of the input), and that a new input on the
 * reused workspace gives a fresh workspace's trace; and a chain of models that changes
 * the time cubics' kinematic cache level, their muscle level or both from one run to the
 * next (test_levels). It also checks that the change was seen
 * at all (the force trace moved) for every entry that can affect the simulation.
 *
 * pf_sim_set_input_near (an encoder-size change of the angles, the geometry carried over
 * from a simulated workspace to first order): the force and pose angles differ from the
 * closed-form run by under 1 % of what the angle change moves them; a change larger than
 * the limit, or another linkage, gives the closed-form run bit for bit; misuse is refused.
 */
#include "pf_model.h"
#include "pf_math.h"
#include "../pf_test.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define RAD(d) ((d) * PF_PI / 180.0)
#define N 2201 /* 2.2 s at 1 kHz: rest, a flexion step with contact, an extension step */

static double T[N], A[N];

static void make_input(void) {
  static const double lv[3] = {15, 45, 25};
  for (int i = 0; i < N; i++) {
    const double t = i * 1e-3;
    int k = i / 1000;
    if (k > 2) k = 2;
    const double tt = t - k;
    double v = lv[k];
    if (k >= 1 && tt < 0.08) v = lv[k - 1] + (lv[k] - lv[k - 1]) * tt / 0.08;
    T[i] = t;
    A[i] = RAD(v);
  }
}

typedef struct result {
  int status;
  char msg[1100];
  double *cols; /* pf_trace_ncols() x N */
  pf_sim_stats st;
} result;

static void simulate(const pf_params *p, pf_sim *s, result *r) {
  pf_error err;
  memset(r->cols, 0, sizeof(double) * N * (size_t)pf_trace_ncols());
  memset(&r->st, 0, sizeof r->st);
  r->msg[0] = '\0';
  pf_model *m = pf_model_create(p, &err);
  r->status = m ? pf_simulate(m, s, &err) : err.status;
  if (r->status != PF_OK) {
    snprintf(r->msg, sizeof r->msg, "%s", err.msg);
  } else {
    const pf_trace *tr = pf_sim_trace(s);
    for (int c = 0; c < pf_trace_ncols(); c++)
      memcpy(r->cols + (size_t)c * N, pf_trace_col(tr, c), sizeof(double) * N);
    r->st = *pf_sim_get_stats(s);
  }
  pf_model_destroy(m);
}

static int same(const result *a, const result *b) {
  if (a->status != b->status || strcmp(a->msg, b->msg) != 0) return 0;
  if (a->status != PF_OK) return 1;
  return memcmp(a->cols, b->cols, sizeof(double) * N * (size_t)pf_trace_ncols()) == 0 &&
         a->st.rhs_evals == b->st.rhs_evals && a->st.steps == b->st.steps &&
         a->st.rejected == b->st.rejected;
}

static int nwords(const pf_param_desc *d) {
  int k = 1;
  for (const char *c = d->words; *c; c++) k += *c == '|';
  return k;
}

/* p with entry i changed to a nearby valid value (0 if none was found). */
static int perturb(const pf_params *p0, int i, pf_params *p) {
  const pf_param_desc *d = pf_param_info(i);
  const double v = pf_param_get(p0, i);
  double cand[4];
  int nc = 0;
  if (strcmp(d->name, "valve.V_max") == 0) {
    cand[nc++] = 0.8; /* the controller output rarely exceeds 1 V here: make it saturate */
  } else if (d->kind == PF_PARAM_WORD) {
    cand[nc++] = fmod(v + 1, nwords(d));
  } else if (isnan(v)) {
    cand[nc++] = RAD(21);
  } else if (v == 0) {
    cand[nc++] = 1e-3;
    cand[nc++] = -1e-3;
  } else {
    cand[nc++] = v * (1 + 1e-3);
    cand[nc++] = v * (1 - 1e-3);
    cand[nc++] = -v;
  }
  for (int k = 0; k < nc; k++) {
    *p = *p0;
    if (pf_param_set(p, i, cand[k], NULL) == PF_OK && pf_params_validate(p, NULL) == PF_OK)
      return 1;
  }
  return 0;
}

/* max |a - b| over the N samples */
static double maxdiff(const double *a, const double *b) {
  double d = 0;
  for (int i = 0; i < N; i++) d = fmax(d, fabs(a[i] - b[i]));
  return d;
}

static void test_input_near(const pf_params *p0, pf_sim *ref, const result *nom) {
  pf_error err;
  static double AP[N];
  for (int i = 0; i < N; i++) AP[i] = A[i] + RAD(0.045) * sin(0.37 * i); /* below 0.05 deg */
  const size_t ncol = (size_t)pf_trace_ncols();
  result near, exact;
  near.cols = malloc(sizeof(double) * N * ncol);
  exact.cols = malloc(sizeof(double) * N * ncol);
  pf_sim *s = pf_sim_create(N, &err), *sx = pf_sim_create(N, &err);
  CHECK(s && sx && near.cols && exact.cols);
  CHECK(pf_sim_set_input(sx, N, T, AP, NULL, &err) == PF_OK);
  simulate(p0, sx, &exact);
  CHECK(pf_sim_set_input_near(s, ref, AP, PF_NEAR_MAX_DA, &err) == PF_OK);
  simulate(p0, s, &near);
  CHECK(near.status == PF_OK && exact.status == PF_OK);
  const int cF = 2, cth[3] = {12, 13, 14}; /* F_N; theta1, theta2, beta (pf_trace order) */
  CHECK(strcmp(pf_trace_colname(cF), "F_N") == 0 && strcmp(pf_trace_colname(cth[0]), "theta1_rad") == 0);
  const int cols[4] = {cF, cth[0], cth[1], cth[2]};
  for (int k = 0; k < 4; k++) {
    const double *xn = near.cols + (size_t)cols[k] * N, *xx = exact.cols + (size_t)cols[k] * N;
    const double moved = maxdiff(xx, nom->cols + (size_t)cols[k] * N), off = maxdiff(xn, xx);
    printf("input_near %-11s: the angle change moves it by %.3g, first order is off by %.3g\n",
           pf_trace_colname(cols[k]), moved, off);
    CHECK(moved > 0 && off < 0.01 * moved);
  }
  /* beyond the limit: the closed form, bit for bit */
  CHECK(pf_sim_set_input_near(s, ref, AP, RAD(0.01), &err) == PF_OK);
  simulate(p0, s, &near);
  CHECK(same(&near, &exact));
  /* another linkage than the one ref's cache holds: the closed form for it */
  pf_params p1 = *p0;
  p1.linkage.l1 *= 1.001;
  CHECK(pf_sim_set_input_near(s, ref, AP, PF_NEAR_MAX_DA, &err) == PF_OK);
  simulate(&p1, s, &near);
  CHECK(pf_sim_set_input(sx, N, T, AP, NULL, &err) == PF_OK);
  simulate(&p1, sx, &exact);
  CHECK(near.status == PF_OK && same(&near, &exact));
  CHECK(pf_sim_set_input_near(ref, ref, AP, PF_NEAR_MAX_DA, &err) == PF_ERR_INVALID);
  CHECK(pf_sim_set_input_near(s, ref, AP, 2 * PF_NEAR_MAX_DA, &err) == PF_ERR_INVALID);
  CHECK_STR_CONTAINS(err.msg, "max_da_rad");
  pf_sim_destroy(s);
  pf_sim_destroy(sx);
  free(near.cols);
  free(exact.cols);
}

/* Model k of the chain in test_levels. Against the one before, each changes the muscle
 * level of the time cubics (a muscle or spring entry), the kinematic level (input.interp),
 * both, or neither (Kp); 6 and 8 shorten the muscle so that its length leaves (0, h) on
 * part of the input (the tolerances then come from the samples inside it; the run fails). */
static int level_model(const pf_params *p0, int k, double l0_short, pf_params *p) {
  static const char what[] = "EEmkkKD-DE"; /* E, n_i (m), k_m, Kp, Domain, - nominal */
  if (k >= (int)sizeof what - 1) return 0;
  *p = *p0;
  if ((k >= 1 && k <= 3) || k == 8) p->input.interp = PF_INTERP_LINEAR;
  switch (what[k]) {
  case 'E': p->muscle.E *= 1.01; break;
  case 'm': p->muscle.n_i *= 1.002; break;
  case 'k': p->spring.k_m *= 1.05; break;
  case 'K': p->controller.Kp *= 1.01; break;
  case 'D': p->muscle.l0 = l0_short; break;
  default: break;
  }
  return 1;
}

/* The time cubics' two cache levels (model/sim_internal.h: the kinematic one keyed on
 * pf_params.input, the muscle one on .muscle and .spring): a chain of models on one
 * workspace (level_model), every run bit-identical to a fresh workspace's. */
static void test_levels(const pf_params *p0, pf_sim *s, const result *nom, result *reused, result *fresh) {
  pf_error err;
  pf_sim *sf = pf_sim_create(N, &err);
  CHECK(sf != NULL);
  const int cs = 11; /* stroke_m: the muscle length is l0 - stroke */
  CHECK(strcmp(pf_trace_colname(cs), "stroke_m") == 0);
  double smin = INFINITY, smax = -INFINITY;
  for (int i = 0; i < N; i++) {
    smin = fmin(smin, nom->cols[(size_t)cs * N + i]);
    smax = fmax(smax, nom->cols[(size_t)cs * N + i]);
  }
  const double l0_short = 0.5 * (smin + smax); /* l <= 0 where the stroke is above it */
  pf_params p;
  int k, failed = 0;
  for (k = 0; level_model(p0, k, l0_short, &p); k++) {
    CHECK(pf_sim_set_input(sf, N, T, A, NULL, &err) == PF_OK);
    simulate(&p, s, reused);
    simulate(&p, sf, fresh);
    if (!same(reused, fresh)) fprintf(stderr, "levels: model %d: reused workspace differs from a fresh one\n", k);
    CHECK(same(reused, fresh));
    failed += reused->status == PF_ERR_DOMAIN;
  }
  printf("levels: %d models chained on one workspace, %d of them outside the muscle's domain, all bit-identical\n",
         k, failed);
  CHECK(failed == 2);
  simulate(p0, s, reused);
  CHECK(same(reused, nom));
  pf_sim_destroy(sf);
}

int main(void) {
  make_input();
  pf_params p0;
  pf_default_params(&p0);
  p0.object.alpha_contact = RAD(20);
  pf_error err;
  const size_t ncol = (size_t)pf_trace_ncols();
  result nom, nom2, reused, fresh;
  result *rs[4] = {&nom, &nom2, &reused, &fresh};
  for (int k = 0; k < 4; k++) rs[k]->cols = malloc(sizeof(double) * N * ncol);
  pf_sim *s = pf_sim_create(N, &err), *s2 = pf_sim_create(N, &err);
  CHECK(s && s2);
  CHECK(pf_sim_set_input(s, N, T, A, NULL, &err) == PF_OK);
  CHECK(pf_sim_set_input(s2, N, T, A, NULL, &err) == PF_OK);
  simulate(&p0, s, &nom);
  CHECK(nom.status == PF_OK);
  test_input_near(&p0, s, &nom);

  /* entries that cannot change the trace: the working range only triggers a warning, the
   * step budget and the largest step are not reached here */
  static const char *no_effect[] = {"linkage.alpha_min", "linkage.alpha_max", "solver.max_steps",
                                    "solver.h_max", NULL};
  int tried = 0, moved = 0;
  for (int i = 0; i < pf_param_count(); i++) {
    const pf_param_desc *d = pf_param_info(i);
    pf_params p;
    if (!perturb(&p0, i, &p)) {
      printf("%-24s no valid neighbour, skipped\n", d->name);
      continue;
    }
    tried++;
    simulate(&p, s, &reused); /* s holds the cache of the nominal model */
    simulate(&p, s2, &fresh);
    pf_sim_set_input(s2, N, T, A, NULL, &err); /* s2 starts cold again next time */
    const int ok = same(&reused, &fresh);
    if (!ok) fprintf(stderr, "%s: reused workspace differs from a fresh one\n", d->name);
    CHECK(ok);
    const int changed = reused.status != PF_OK || memcmp(reused.cols + 2 * N, nom.cols + 2 * N,
                                                         sizeof(double) * N) != 0;
    int expect_change = 1;
    for (int k = 0; no_effect[k]; k++) expect_change &= strcmp(no_effect[k], d->name) != 0;
    if (expect_change && !changed) fprintf(stderr, "%s: changing it did not change F\n", d->name);
    CHECK(changed || !expect_change);
    moved += changed;
    simulate(&p0, s, &nom2); /* back to the nominal model on the reused workspace */
    CHECK(same(&nom, &nom2));
  }
  printf("%d of %d entries tried, %d changed the force trace; all reused runs bit-identical\n",
         tried, pf_param_count(), moved);
  /* a linkage that assembles the first samples (15 deg) but not the later ones (45 deg):
   * the refill of the geometry cache fails half-way; the nominal model afterwards must not
   * find a cache that looks valid for it */
  pf_params pa = p0;
  pa.linkage.l1 *= 1.2;
  simulate(&pa, s, &reused);
  CHECK(reused.status == PF_ERR_ASSEMBLY);
  CHECK_STR_CONTAINS(reused.msg, "cannot be assembled");
  simulate(&p0, s, &nom2);
  CHECK(same(&nom, &nom2));
  test_levels(&p0, s, &nom, &reused, &fresh);
  /* a new input on the reused workspace (other angles and times): every trace column,
   * also those written with the caches rather than per run (time, alpha1, l5, stroke,
   * angles), is that of a fresh workspace */
  static double T2[N], A2[N];
  for (int i = 0; i < N; i++) {
    T2[i] = 0.5 + 1.1e-3 * i;
    A2[i] = A[i] + RAD(3) * sin(1e-3 * i);
  }
  pf_sim *s3 = pf_sim_create(N, &err);
  CHECK(s3 && pf_sim_set_input(s, N, T2, A2, NULL, &err) == PF_OK &&
        pf_sim_set_input(s3, N, T2, A2, NULL, &err) == PF_OK);
  simulate(&p0, s, &reused);
  simulate(&p0, s3, &fresh);
  CHECK(reused.status == PF_OK && same(&reused, &fresh) && !same(&reused, &nom));
  pf_sim_destroy(s3);
  CHECK(tried >= pf_param_count() - 1);
  pf_sim_destroy(s);
  pf_sim_destroy(s2);
  for (int k = 0; k < 4; k++) free(rs[k]->cols);
  PF_TEST_END();
}
