/*
 * plant_draw.h: the randomised draw of every plant parameter around Table 1 shared by the
 * accuracy test (tests/model/test_accuracy.c, wide = 1) and the wide accuracy sweep
 * (bench/sweep_accuracy.c, wider ranges), so that both draw the same family. Each factor
 * is log-uniform on [lo^wide, hi^wide] from the caller's generator, in table order.
 */
#ifndef PF_PLANT_DRAW_H
#define PF_PLANT_DRAW_H

#include "pf_model.h"
#include "pf_random.h"

#include <math.h>

static inline double pf_draw_lurand(pf_rng *r, double a, double b) {
  const double la = log(a), lb = log(b);
  return exp(la + (lb - la) * pf_rng_uniform(r));
}

/* Multiply each plant parameter of p by a factor drawn from r; b is kept below 0.95. */
static inline void pf_draw_plant(pf_rng *r, pf_params *p, double wide) {
  struct { double *v; double lo, hi; } rel[] = {
      {&p->muscle.E, 0.5, 2.0},        {&p->muscle.n_i, 0.9, 1.1},   {&p->muscle.s_i, 0.7, 1.4},
      {&p->muscle.r_i, 0.8, 1.25},     {&p->muscle.l_i, 0.97, 1.03}, {&p->muscle.h, 0.99, 1.01},
      {&p->muscle.l0, 0.995, 1.005},   {&p->spring.k_m, 0.5, 2.0},   {&p->spring.F_m0, 0.7, 1.3},
      {&p->spring.C_att1, 0.97, 1.03}, {&p->valve.K_V, 0.8, 1.25},   {&p->valve.zeta, 0.7, 1.5},
      {&p->valve.omega_n, 0.7, 1.5},   {&p->flow.C, 0.5, 2.0},       {&p->flow.b, 0.5, 1.3},
      {&p->object.K_obj, 0.5, 3.0},    {&p->linkage.m_c, 0.3, 2.0},  {&p->linkage.l1, 0.99, 1.01},
      {&p->linkage.l4, 0.99, 1.01},    {&p->linkage.h0, 0.9, 1.1},   {&p->linkage.hx1, 0.9, 1.1},
      {&p->linkage.d2, 0.8, 1.2},      {&p->linkage.g2, 0.8, 1.2},   {&p->environment.T, 0.95, 1.05},
  };
  for (size_t k = 0; k < sizeof rel / sizeof rel[0]; k++)
    *rel[k].v *= pf_draw_lurand(r, pow(rel[k].lo, wide), pow(rel[k].hi, wide));
  if (p->flow.b >= 0.95) p->flow.b = 0.95;
}

#endif
