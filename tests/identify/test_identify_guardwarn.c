/*
 * test_identify_guardwarn.c: identify surfaces the model's accuracy guard (model/guard.c,
 * docs/model.md section 9) on its simulations at the estimate. Two synthetic recordings,
 * each simulated at identify's fit tolerance (1e-8) on the first 4.6 s of the 'steps'
 * input of datasets/synthetic/steps_clean.csv, with muscle.E fitted from 5 % off:
 *   - a lightly damped loop (Kp = 1 V/N, Ki = 2 V/(N s), Kd = 0.01 V s/N, as in
 *     sensitivity's bench): the guard's refinement run there runs out of solver.max_steps,
 *     so it warns (PF_GUARD_WARN | PF_GUARD_BUDGET). The result's guard[0] must carry the
 *     warning, nguard_warned = 1, and the report and the summary text must name it;
 *   - the default controller: no warning, guard[0] without PF_GUARD_WARN, no such text.
 * Each result's guard[0] must also equal the guard bits of a plain simulation at the
 * estimate (the field is that run's, not a leftover of the fit). Assumes PF_SOURCE_DIR
 * points at the source tree (set by CMake); writes its reports under a scratch directory
 * (pf_test_scratch_dir, removed at the end).
 */
#include "pf_identify.h"
#include "pf_math.h"
#include "../pf_test.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#ifndef PF_SOURCE_DIR
#define PF_SOURCE_DIR "."
#endif

#define FIT_RTOL 1e-8 /* pf_id_default_options' fit_rtol */
#define T_END_S 4.595 /* the guard warns on the lightly damped loop from about 4 s on */

static void truth(pf_params *p, int light) {
  pf_default_params(p);
  p->object.alpha_contact = 20 * PF_PI / 180; /* the file's header comment */
  if (light) {
    p->controller.Kp = 1.0;
    p->controller.Ki = 2.0;
    p->controller.Kd = 0.01;
  }
}

/* Simulates p at the fit tolerance on d's input into d->force_N; the guard bits, -1 on
 * failure. */
static int simulate(const pf_params *pin, pf_run_data *d, int store) {
  pf_params p = *pin;
  p.solver.rtol = p.solver.atol = FIT_RTOL;
  pf_error err;
  pf_sim *s = pf_sim_create(d->n, &err);
  pf_model *m = s ? pf_model_create(&p, &err) : NULL;
  int st = m ? pf_sim_set_input(s, d->n, d->time_s, d->alpha1_rad, NULL, &err) : err.status;
  if (!st) st = pf_simulate(m, s, &err);
  if (st) fprintf(stderr, "simulation failed: %s\n", err.msg);
  const int g = st ? -1 : pf_sim_get_stats(s)->guard;
  if (!st && store) memcpy(d->force_N, pf_sim_trace(s)->F_N, d->n * sizeof *d->force_N);
  pf_model_destroy(m);
  pf_sim_destroy(s);
  return g;
}

static void one_case(pf_run_data *d, int light, const char *tmp) {
  static pf_id_result res;
  pf_params p;
  truth(&p, light);
  const int g_truth = simulate(&p, d, 1);
  fprintf(stderr, "%s loop: guard bits at the truth %d\n", light ? "lightly damped" : "default", g_truth);
  CHECK(g_truth >= 0);
  CHECK(!!(g_truth & PF_GUARD_WARN) == light); /* the case is what it claims */

  pf_id_run run;
  memset(&run, 0, sizeof run);
  run.data = d;
  run.params = p;
  run.params.muscle.E *= 1.05;
  pf_error err;
  pf_id_spec spec;
  CHECK(pf_id_spec_init(&spec, "muscle.E", &run.params, &err) == PF_OK);
  pf_id_options o;
  pf_id_default_options(&o);
  o.nthreads = 1;
  const int st = pf_identify(&run, 1, &spec, &o, &res, &err);
  if (st) fprintf(stderr, "identify: %s\n", err.msg);
  CHECK(st == PF_OK);
  if (st) return;
  fprintf(stderr, "  E = %.6g Pa (truth %.6g), guard[0] = %d, target %.3g N, verdict %s\n", res.value[0],
          p.muscle.E, res.guard[0], res.guard_target_N[0], pf_id_verdict_name(res.verdict));
  CHECK(fabs(res.value[0] / p.muscle.E - 1) < 1e-3); /* well determined: the fit worked */
  CHECK_NEAR(res.guard_target_N[0], PF_GUARD_TARGET_ATOL * FIT_RTOL, 1e-12);
  /* the field is the guard of the simulation at the estimate */
  pf_params pe = p;
  pe.muscle.E = res.value[0];
  pf_run_data dd = *d;
  const int g_est = simulate(&pe, &dd, 0);
  CHECK(res.guard[0] == g_est);
  CHECK(!!(res.guard[0] & PF_GUARD_WARN) == light);
  CHECK(res.nguard_warned == light);
  /* a guard warning is never an "ok" verdict, and the verdict says why */
  if (light) {
    CHECK(res.verdict != PF_ID_VERDICT_OK);
    CHECK_STR_CONTAINS(res.verdict_msg, "the accuracy guard warned about the simulation at the estimate");
  } else {
    CHECK(!strstr(res.verdict_msg, "accuracy guard"));
  }

  char text[4096];
  pf_id_guard_text(&res, &run, 1, text, sizeof text);
  char *sum = malloc(65536);
  CHECK(sum != NULL);
  if (!sum) return;
  pf_id_summary_text(&res, &run, 1, sum, 65536);
  char dir[1200];
  snprintf(dir, sizeof dir, "%s/%s", tmp, light ? "light" : "default");
  pf_id_report_input in = {.title = "guard", .runs = &run, .nruns = 1, .opt = &o};
  CHECK(pf_id_write_report(dir, &in, &res, &err) == PF_OK);
  char path[1300];
  snprintf(path, sizeof path, "%s/report.md", dir);
  char *rep = pf_test_slurp(path);
  CHECK(rep != NULL);
  if (light) {
    CHECK_STR_CONTAINS(text, "accuracy guard: steps_clean.csv: the model trace at the estimate");
    CHECK_STR_CONTAINS(text, "may be off by more than 1e-06 N");
    CHECK_STR_CONTAINS(text, "step budget solver.max_steps");
    CHECK_STR_CONTAINS(sum, "WARNING: accuracy guard: steps_clean.csv");
    if (rep) CHECK_STR_CONTAINS(rep, "accuracy guard: steps_clean.csv: the model trace at the estimate");
  } else {
    CHECK(text[0] == '\0');
    CHECK(strstr(sum, "accuracy guard") == NULL);
    CHECK(rep == NULL || strstr(rep, "accuracy guard") == NULL);
  }
  free(rep);
  free(sum);
}

int main(void) {
  char path[1024];
  snprintf(path, sizeof path, "%s/datasets/synthetic/steps_clean.csv", PF_SOURCE_DIR);
  pf_run_data d;
  pf_error err;
  if (pf_run_read(path, &d, &err)) {
    fprintf(stderr, "%s\n", err.msg);
    return 1;
  }
  size_t n = 0;
  while (n < d.n && d.time_s[n] <= T_END_S) n++;
  d.n = n;
  char tmp[1024];
  if (pf_test_scratch_dir("guardwarn", tmp, sizeof tmp)) {
    one_case(&d, 1, tmp);
    one_case(&d, 0, tmp);
    pf_test_rm_rf(tmp);
  }
  pf_run_free(&d);
  PF_TEST_END();
}
