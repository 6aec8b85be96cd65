/* guard_run.h: one simulation of a parameter set on an input for the accuracy guard's
 * tests (test_accuracy_guard.c, test_accuracy_silent.c): a new model of p, the input
 * (n samples of t, a1 in rad) into the caller's workspace s, exact kinematics or the
 * cached ones, the guard's refinement on or off (pf__sim_set_guard). Returns the status;
 * a failure is printed. Needs pf_model.h and the internal header with
 * pf_sim_set_exact_kinematics and pf__sim_set_guard included first. */
#ifndef PF_TEST_GUARD_RUN_H
#define PF_TEST_GUARD_RUN_H

#include <stdio.h>

static inline int pf_test_guard_run(const pf_params *p, size_t n, const double *t, const double *a, pf_sim *s,
                                    int exact, int guard) {
  pf_error err;
  pf_model *m = pf_model_create(p, &err);
  int st = m ? pf_sim_set_input(s, n, t, a, NULL, &err) : err.status;
  pf_sim_set_exact_kinematics(s, exact);
  pf__sim_set_guard(s, guard);
  if (st == PF_OK) st = pf_simulate(m, s, &err);
  if (st != PF_OK) fprintf(stderr, "simulation failed: %s\n", err.msg);
  pf_model_destroy(m);
  return st;
}

#endif
