/*
 * lsq_ceres.cc: the C shim over Ceres Solver 2.1 declared in pf_lsq.h (the only C++ file
 * of pamfinger, C++17). It maps pf_lsq_options onto ceres::Solver::Options, wraps the
 * user's C callbacks in ceres::CostFunction objects (numeric differentiation through
 * ceres::DynamicNumericDiffCostFunction, or the user Jacobian), adds bounds and a robust
 * loss, runs ceres::Solve, and computes the covariance with ceres::Covariance (DENSE_SVD).
 *
 * Assumptions / design:
 *   - A fresh ceres::Problem is built for every solve and covariance call, over a private
 *     copy of x; so the pf_lsq object only holds plain data (sizes, callbacks, bounds,
 *     stored options, last message) and nothing of Ceres survives between calls.
 *   - Silence. Ceres runs with logging_type = SILENT and minimizer_progress_to_stdout =
 *     false. Ceres still has a few unconditional glog LOG(WARNING/ERROR) statements; the
 *     shim makes sure none is reached on normal operation instead of touching glog's
 *     global flags or calling google::InitGoogleLogging (there is NO one-time init and no
 *     global state here):
 *       * Solver::Options::IsValid() is checked by us before Solve (Solve logs otherwise);
 *       * every residual / Jacobian value is checked for finiteness by our wrapper, which
 *         reports a failed evaluation instead of letting Ceres find the NaN (it logs then);
 *       * the covariance rank test is done by us (Eigen SVD of the same Jacobian) before
 *         ceres::Covariance::Compute, which logs when it finds J rank deficient;
 *       * bounds and sizes are validated by us, so no CHECK() in Ceres can fire.
 *     VLOG output needs --v >= 1, which is off by default.
 *   - No exception crosses the C boundary: every extern "C" function body is wrapped in
 *     try { } catch (const std::bad_alloc&) { } catch (...) { }.
 */
#include "pf_lsq.h"

#include <ceres/ceres.h>
#include <ceres/covariance.h>

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <limits>
#include <memory>
#include <new>
#include <string>
#include <vector>

struct pf_lsq {
  int n = 0;
  int m = 0;
  pf_lsq_residual_fn f = nullptr;
  pf_lsq_jacobian_fn jac = nullptr;
  int lazy_jacobian = 0;   // see pf_lsq_set_jacobian_lazy
  void *user = nullptr;
  std::vector<double> lo, hi;   // n entries each, +-inf where unbounded
  pf_lsq_options opt{};         // stored options (used by pf_lsq_covariance)
  char msg[PF_ERRMSG_LEN] = {0};
};

namespace {

const char kEmpty[] = "";

// Records a message in the object (if any) and in err (if any); returns status.
#if defined(__GNUC__)
__attribute__((format(printf, 4, 5)))
#endif
pf_status fail(pf_lsq *p, pf_error *err, pf_status status, const char *fmt, ...) {
  char buf[PF_ERRMSG_LEN];
  va_list ap;
  va_start(ap, fmt);
  std::vsnprintf(buf, sizeof buf, fmt, ap);
  va_end(ap);
  if (p) std::memcpy(p->msg, buf, sizeof buf);
  return pf_seterr(err, status, "%s", buf);
}

void succeed(pf_lsq *p, pf_error *err) {
  if (p) p->msg[0] = '\0';
  pf_clearerr(err);
}

bool all_finite(const double *v, long count) {
  for (long i = 0; i < count; ++i)
    if (!std::isfinite(v[i])) return false;
  return true;
}

// Robust loss applied per residual INSIDE our cost function. Ceres applies a LossFunction
// to the squared norm of a whole residual block, and we have a single block of m
// residuals, so handing the loss to Ceres would robustify the total sum instead of each
// residual. We instead let Ceres minimise plain least squares over the transformed
// residuals  t(r) = sign(r) sqrt(rho(r^2))  whose half sum of squares is exactly
// 1/2 sum rho(r_i^2); dt/dr = rho'(r^2) |r| / sqrt(rho(r^2)) (-> 1 as r -> 0).
class Loss {
 public:
  explicit Loss(const pf_lsq_options &o) {
    switch (o.loss) {
      case PF_LSQ_LOSS_HUBER: f_.reset(new ceres::HuberLoss(o.loss_scale)); break;
      case PF_LSQ_LOSS_CAUCHY: f_.reset(new ceres::CauchyLoss(o.loss_scale)); break;
      case PF_LSQ_LOSS_SOFTL1: f_.reset(new ceres::SoftLOneLoss(o.loss_scale)); break;
      default: break;
    }
  }
  bool active() const { return f_ != nullptr; }
  // Transforms r[0..m-1] in place and, if J is not NULL, the rows of J (m x n).
  void apply(double *r, double *J, int m, int n) const {
    if (!f_) return;
    for (int i = 0; i < m; ++i) {
      const double a = std::fabs(r[i]), s = a * a;
      double rho[3];
      f_->Evaluate(s, rho);
      const double root = std::sqrt(rho[0]);
      const double d = (a > 0 && root > 0) ? rho[1] * a / root : 1.0;
      r[i] = std::copysign(root, r[i]);
      if (J)
        for (int j = 0; j < n; ++j) J[static_cast<long>(i) * n + j] *= d;
    }
  }

 private:
  std::unique_ptr<ceres::LossFunction> f_;
};

// Evaluation statistics of one solve (failed evaluations in a row at the end).
struct EvalStats {
  int consecutive_failures = 0;
  int failures = 0;
};

// Functor for ceres::DynamicNumericDiffCostFunction: user residuals, then the loss.
struct ResidualFunctor {
  const pf_lsq *p;
  const Loss *loss;
  bool operator()(double const *const *parameters, double *residuals) const {
    if (p->f(parameters[0], residuals, p->user) != 0) return false;
    if (!all_finite(residuals, p->m)) return false;
    loss->apply(residuals, nullptr, p->m, p->n);
    return all_finite(residuals, p->m);
  }
};

// The one cost function of every problem: the user Jacobian, or numeric differentiation
// of ResidualFunctor; checks every value for finiteness (see file comment) and counts
// failures.
class ShimCost final : public ceres::CostFunction {
 public:
  ShimCost(const pf_lsq *p, const pf_lsq_options &o, EvalStats *stats)
      : p_(p), loss_(o), stats_(stats) {
    set_num_residuals(p->m);
    mutable_parameter_block_sizes()->push_back(p->n);
    if (p->jac) return;
    ceres::NumericDiffOptions nd;
    nd.relative_step_size = o.diff_relative_step;
    nd.ridders_relative_initial_step_size = o.ridders_initial_step;
    switch (o.diff_method) {
      case PF_LSQ_DIFF_FORWARD: numeric_.reset(make_numeric<ceres::FORWARD>(nd)); break;
      case PF_LSQ_DIFF_RIDDERS: numeric_.reset(make_numeric<ceres::RIDDERS>(nd)); break;
      default: numeric_.reset(make_numeric<ceres::CENTRAL>(nd)); break;
    }
  }
  // Ceres evaluates a candidate point with residuals only and, if it accepts the step,
  // the Jacobian there; a Jacobian failure at that stage (or at the start) makes Ceres
  // LOG(ERROR) "Terminating: Residual and Jacobian evaluation failed." unconditionally.
  // So a residual-only request also evaluates (and caches) the Jacobian: a point whose
  // Jacobian fails is rejected as a failed step before Ceres can accept it, and the
  // Jacobian Ceres then asks for at the accepted point comes from the cache.
  bool Evaluate(double const *const *parameters, double *residuals,
                double **jacobians) const override {
    const int n = p_->n, m = p_->m;
    const double *x = parameters[0];
    const bool want_j = jacobians != nullptr && jacobians[0] != nullptr;
    // With lazy_jacobian the user promises that the Jacobian never fails where the
    // residuals succeed: a residual-only request then costs one residual evaluation.
    const bool need_j = want_j || !p_->lazy_jacobian;
    bool ok;
    const bool same = cache_ok_ && std::equal(x, x + n, cache_x_.begin());
    if (same && (cache_j_ok_ || !need_j)) {
      std::copy(cache_r_.begin(), cache_r_.end(), residuals);
      if (want_j) std::copy(cache_j_.begin(), cache_j_.end(), jacobians[0]);
      ok = true;
    } else {
      cache_x_.assign(x, x + n);
      cache_r_.resize(static_cast<size_t>(m));
      cache_j_.resize(static_cast<size_t>(m) * n);
      double *jac = cache_j_.data();
      ok = eval(parameters, cache_r_.data(), need_j ? &jac : nullptr);
      cache_ok_ = ok;
      cache_j_ok_ = ok && need_j;
      if (ok) {
        std::copy(cache_r_.begin(), cache_r_.end(), residuals);
        if (want_j) std::copy(cache_j_.begin(), cache_j_.end(), jacobians[0]);
      }
    }
    if (stats_) {
      if (ok) {
        stats_->consecutive_failures = 0;
      } else {
        stats_->consecutive_failures++;
        stats_->failures++;
      }
    }
    return ok;
  }

 private:
  template <ceres::NumericDiffMethodType M>
  ceres::CostFunction *make_numeric(const ceres::NumericDiffOptions &nd) const {
    auto *c = new ceres::DynamicNumericDiffCostFunction<ResidualFunctor, M>(
        new ResidualFunctor{p_, &loss_}, ceres::TAKE_OWNERSHIP, nd);
    c->AddParameterBlock(p_->n);
    c->SetNumResiduals(p_->m);
    return c;
  }
  bool eval(double const *const *parameters, double *residuals, double **jacobians) const {
    const long mn = static_cast<long>(p_->m) * p_->n;
    double *J = (jacobians != nullptr) ? jacobians[0] : nullptr;
    if (numeric_) {
      if (!numeric_->Evaluate(parameters, residuals, jacobians)) return false;
    } else {
      if (p_->jac(parameters[0], residuals, J, p_->user) != 0) return false;
      if (!all_finite(residuals, p_->m)) return false;
      if (J && !all_finite(J, mn)) return false;
      loss_.apply(residuals, J, p_->m, p_->n);
    }
    if (!all_finite(residuals, p_->m)) return false;
    if (J && !all_finite(J, mn)) return false;
    return true;
  }

  const pf_lsq *p_;
  Loss loss_;
  EvalStats *stats_;
  std::unique_ptr<ceres::CostFunction> numeric_;
  // Cache of the last successful evaluation (one solve runs single-threaded over our
  // single residual block, so no locking is needed; see Evaluate).
  mutable bool cache_ok_ = false;
  mutable bool cache_j_ok_ = false; // cache_j_ belongs to cache_x_
  mutable std::vector<double> cache_x_, cache_r_, cache_j_;
};

// Validates our options (the ones Ceres does not check itself, or checks with a log).
bool check_options(const pf_lsq_options &o, std::string *why) {
  char b[256];
  auto bad = [&](const char *what) { *why = what; return false; };
  if (o.trust_region != PF_LSQ_LEVENBERG_MARQUARDT && o.trust_region != PF_LSQ_DOGLEG)
    return bad("options.trust_region must be PF_LSQ_LEVENBERG_MARQUARDT or PF_LSQ_DOGLEG");
  if (o.dogleg_type != PF_LSQ_DOGLEG_TRADITIONAL && o.dogleg_type != PF_LSQ_DOGLEG_SUBSPACE)
    return bad("options.dogleg_type must be TRADITIONAL or SUBSPACE");
  if (o.linear_solver < PF_LSQ_DENSE_QR || o.linear_solver > PF_LSQ_CGNR)
    return bad("options.linear_solver is not a pf_lsq_linear_solver");
  if (o.diff_method < PF_LSQ_DIFF_CENTRAL || o.diff_method > PF_LSQ_DIFF_RIDDERS)
    return bad("options.diff_method is not a pf_lsq_diff_method");
  if (o.loss < PF_LSQ_LOSS_NONE || o.loss > PF_LSQ_LOSS_SOFTL1)
    return bad("options.loss is not a pf_lsq_loss");
  if (o.loss != PF_LSQ_LOSS_NONE && !(o.loss_scale > 0 && std::isfinite(o.loss_scale))) {
    std::snprintf(b, sizeof b, "options.loss_scale = %g, expected a finite value > 0",
                  o.loss_scale);
    *why = b;
    return false;
  }
  if (o.max_iterations < 0) return bad("options.max_iterations must be >= 0");
  if (o.num_threads < 1) return bad("options.num_threads must be >= 1");
  if (o.bound_line_search_iterations < 0) return bad("options.bound_line_search_iterations must be >= 0");
  if (!(o.diff_relative_step > 0 && o.diff_relative_step < 1))
    return bad("options.diff_relative_step must be in (0, 1)");
  if (!(o.ridders_initial_step > 0 && o.ridders_initial_step < 1))
    return bad("options.ridders_initial_step must be in (0, 1)");
  if (!(o.cov_min_rcond >= 0 && o.cov_min_rcond < 1))
    return bad("options.cov_min_rcond must be in [0, 1)");
  if (o.cov_null_space_rank < -1) return bad("options.cov_null_space_rank must be >= -1");
  return true;
}

ceres::Solver::Options to_ceres(const pf_lsq_options &o) {
  ceres::Solver::Options c;
  c.minimizer_type = ceres::TRUST_REGION;
  c.trust_region_strategy_type =
      o.trust_region == PF_LSQ_DOGLEG ? ceres::DOGLEG : ceres::LEVENBERG_MARQUARDT;
  c.dogleg_type =
      o.dogleg_type == PF_LSQ_DOGLEG_SUBSPACE ? ceres::SUBSPACE_DOGLEG : ceres::TRADITIONAL_DOGLEG;
  switch (o.linear_solver) {
    case PF_LSQ_DENSE_NORMAL_CHOLESKY: c.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY; break;
    case PF_LSQ_SPARSE_NORMAL_CHOLESKY: c.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY; break;
    case PF_LSQ_CGNR: c.linear_solver_type = ceres::CGNR; break;
    default: c.linear_solver_type = ceres::DENSE_QR; break;
  }
  c.max_num_iterations = o.max_iterations;
  c.max_solver_time_in_seconds = o.max_time_s;
  c.function_tolerance = o.function_tolerance;
  c.gradient_tolerance = o.gradient_tolerance;
  c.parameter_tolerance = o.parameter_tolerance;
  c.initial_trust_region_radius = o.initial_trust_region_radius;
  c.max_trust_region_radius = o.max_trust_region_radius;
  c.min_trust_region_radius = o.min_trust_region_radius;
  c.min_relative_decrease = o.min_relative_decrease;
  c.min_lm_diagonal = o.min_lm_diagonal;
  c.max_lm_diagonal = o.max_lm_diagonal;
  c.max_num_consecutive_invalid_steps = o.max_consecutive_invalid_steps;
  c.use_nonmonotonic_steps = o.use_nonmonotonic_steps != 0;
  c.max_consecutive_nonmonotonic_steps = o.max_consecutive_nonmonotonic_steps;
  c.jacobi_scaling = o.jacobi_scaling != 0;
  c.num_threads = o.num_threads;
  c.logging_type = ceres::SILENT;
  c.minimizer_progress_to_stdout = false;
  c.update_state_every_iteration = true;  // the callback sees the current iterate
  // With bounds, Ceres' trust-region minimizer follows the projected step with a line
  // search whose every trial point needs the gradient, i.e. a full Jacobian (13
  // simulations in a 6-parameter fit). 0 = evaluate the projected candidate's cost only.
  c.max_num_line_search_step_size_iterations = o.bound_line_search_iterations;
  return c;
}

// Ceres iteration callback (always installed): records the current accepted iterate
// (Ceres restores the start values when a solve is aborted or fails, so this is how we
// return the best point found) and forwards to the user's C callback, if any.
class IterRecorder final : public ceres::IterationCallback {
 public:
  IterRecorder(const pf_lsq_options &o, const double *x, int n)
      : o_(o), x_(x), n_(n), last_(x, x + n) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary &s) override {
    std::copy(x_, x_ + n_, last_.begin());  // update_state_every_iteration = true
    if (!o_.iter_cb) return ceres::SOLVER_CONTINUE;
    pf_lsq_iter it;
    it.iteration = s.iteration;
    it.cost = s.cost;
    it.cost_change = s.cost_change;
    it.gradient_max_norm = s.gradient_max_norm;
    it.step_norm = s.step_norm;
    it.trust_region_radius = s.trust_region_radius;
    it.step_is_successful = s.step_is_successful ? 1 : 0;
    it.n = n_;
    it.x = last_.data();
    if (o_.iter_cb(&it, o_.iter_user) != 0) {
      cancelled_ = true;
      return ceres::SOLVER_ABORT;
    }
    return ceres::SOLVER_CONTINUE;
  }
  bool cancelled() const { return cancelled_; }
  const std::vector<double> &last() const { return last_; }

 private:
  const pf_lsq_options &o_;
  const double *x_;
  int n_;
  std::vector<double> last_;
  bool cancelled_ = false;
};

void copy_summary(const ceres::Solver::Summary &c, pf_lsq_summary *s) {
  if (!s) return;
  switch (c.termination_type) {
    case ceres::CONVERGENCE: s->termination = PF_LSQ_CONVERGENCE; break;
    case ceres::NO_CONVERGENCE: s->termination = PF_LSQ_NO_CONVERGENCE; break;
    case ceres::USER_SUCCESS: s->termination = PF_LSQ_USER_SUCCESS; break;
    case ceres::USER_FAILURE: s->termination = PF_LSQ_USER_FAILURE; break;
    default: s->termination = PF_LSQ_FAILURE; break;
  }
  std::snprintf(s->message, sizeof s->message, "%s", c.message.c_str());
  s->initial_cost = c.initial_cost;
  s->final_cost = c.final_cost;
  // Ceres' step counts include iteration 0 (the start point); ours do not.
  s->iterations = 0;
  s->successful_steps = 0;
  s->unsuccessful_steps = 0;
  for (const ceres::IterationSummary &it : c.iterations) {
    if (it.iteration == 0) continue;
    s->iterations++;
    if (it.step_is_successful) s->successful_steps++; else s->unsuccessful_steps++;
  }
  s->residual_evaluations = c.num_residual_evaluations;
  s->jacobian_evaluations = c.num_jacobian_evaluations;
  s->total_time_s = c.total_time_in_seconds;
}

void clear_summary(pf_lsq_summary *s) {
  if (!s) return;
  std::memset(s, 0, sizeof *s);
  s->termination = PF_LSQ_FAILURE;
}

pf_status solve_impl(pf_lsq *p, const pf_lsq_options *oin, double *x, pf_lsq_summary *s,
               pf_error *err) {
  pf_lsq_options o;
  if (oin) o = *oin; else pf_lsq_default_options(&o);
  std::string why;
  if (!check_options(o, &why)) return fail(p, err, PF_ERR_INVALID, "pf_lsq_solve: %s", why.c_str());
  p->opt = o;

  const int n = p->n, m = p->m;
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(x[i]))
      return fail(p, err, PF_ERR_INVALID, "pf_lsq_solve: start x[%d] = %g is not finite", i, x[i]);
    if (x[i] < p->lo[i])
      return fail(p, err, PF_ERR_INVALID,
                  "pf_lsq_solve: start x[%d] = %.17g is below its lower bound %.17g "
                  "(expected %.17g <= x[%d] <= %.17g)",
                  i, x[i], p->lo[i], p->lo[i], i, p->hi[i]);
    if (x[i] > p->hi[i])
      return fail(p, err, PF_ERR_INVALID,
                  "pf_lsq_solve: start x[%d] = %.17g is above its upper bound %.17g "
                  "(expected %.17g <= x[%d] <= %.17g)",
                  i, x[i], p->hi[i], p->lo[i], i, p->hi[i]);
  }
  std::vector<double> xw(x, x + n), r(static_cast<size_t>(m));
  EvalStats stats;
  auto cost = std::make_unique<ShimCost>(p, o, &stats);
  {
    // The residuals and the Jacobian at the start must be computable (else Ceres fails and
    // logs): one evaluation of both (cached for Ceres' first request); only when it fails
    // the residuals alone, to say which of the two failed (a user Jacobian's evaluation
    // is often a simulation that gives the residuals too: checking them first cost one
    // more per solve).
    std::vector<double> J(static_cast<size_t>(m) * n);
    const double *params[1] = {xw.data()};
    double *jacs[1] = {J.data()};
    if (!cost->Evaluate(params, r.data(), jacs)) {
      if (p->f(xw.data(), r.data(), p->user) != 0)
        return fail(p, err, PF_ERR_INVALID,
                    "pf_lsq_solve: the residual function failed at the start point");
      for (int i = 0; i < m; ++i)
        if (!std::isfinite(r[i]))
          return fail(p, err, PF_ERR_INVALID,
                      "pf_lsq_solve: residual r[%d] = %g is not finite at the start point", i, r[i]);
      return fail(p, err, PF_ERR_INVALID,
                  "pf_lsq_solve: the Jacobian (%s) failed or is not finite at the start point",
                  p->jac ? "user Jacobian" : "numeric differentiation");
    }
    stats = EvalStats();
  }

  ceres::Solver::Options co = to_ceres(o);
  IterRecorder rec(o, xw.data(), n);
  co.callbacks.push_back(&rec);
  if (!co.IsValid(&why))
    return fail(p, err, PF_ERR_INVALID, "pf_lsq_solve: invalid options: %s", why.c_str());

  ceres::Problem problem;
  problem.AddResidualBlock(cost.release(), nullptr, xw.data());
  for (int i = 0; i < n; ++i) {
    if (std::isfinite(p->lo[i])) problem.SetParameterLowerBound(xw.data(), i, p->lo[i]);
    if (std::isfinite(p->hi[i])) problem.SetParameterUpperBound(xw.data(), i, p->hi[i]);
  }
  ceres::Solver::Summary cs;
  ceres::Solve(co, &problem, &cs);
  copy_summary(cs, s);
  const std::vector<double> &best = rec.last();

  if (rec.cancelled()) {
    std::copy(best.begin(), best.end(), x);
    return fail(p, err, PF_ERR_CANCELLED,
                "pf_lsq_solve: cancelled by the iteration callback after %d iterations",
                s ? s->iterations : static_cast<int>(cs.iterations.size()) - 1);
  }
  // Failed evaluations only shrink Ceres' trust region, and when every candidate fails the
  // radius collapses and Ceres reports CONVERGENCE ("minimum trust region radius"). We
  // call that a failure once max_consecutive_invalid_steps evaluations in a row failed.
  const int max_fail = std::max(1, o.max_consecutive_invalid_steps);
  if (cs.termination_type == ceres::CONVERGENCE && stats.consecutive_failures >= max_fail) {
    std::copy(best.begin(), best.end(), x);
    if (s) {
      s->termination = PF_LSQ_FAILURE;
      std::snprintf(s->message, sizeof s->message,
                    "the last %d residual/Jacobian evaluations failed (Ceres: %s)",
                    stats.consecutive_failures, cs.message.c_str());
    }
    return fail(p, err, PF_ERR_NOCONVERGE,
                "pf_lsq_solve: the last %d residual/Jacobian evaluations failed "
                "(%d failures in all); stopped at the last good point (Ceres: %s)",
                stats.consecutive_failures, stats.failures, cs.message.c_str());
  }
  switch (cs.termination_type) {
    case ceres::CONVERGENCE:
    case ceres::NO_CONVERGENCE:
    case ceres::USER_SUCCESS:
      if (!all_finite(xw.data(), n))  // cannot happen with Ceres; keep x clean anyway
        return fail(p, err, PF_ERR_INTERNAL, "pf_lsq_solve: Ceres returned a non-finite x");
      std::copy(xw.begin(), xw.end(), x);
      succeed(p, err);
      return PF_OK;
    case ceres::USER_FAILURE:
      std::copy(best.begin(), best.end(), x);
      return fail(p, err, PF_ERR_CANCELLED, "pf_lsq_solve: stopped by a callback: %s",
                  cs.message.c_str());
    default:
      std::copy(best.begin(), best.end(), x);
      return fail(p, err, PF_ERR_NOCONVERGE, "pf_lsq_solve: Ceres failed: %s",
                  cs.message.c_str());
  }
}

pf_status covariance_impl(pf_lsq *p, const double *x, double *cov, double *s2_out, pf_error *err) {
  const int n = p->n, m = p->m;
  const pf_lsq_options &o = p->opt;
  if (m <= n)
    return fail(p, err, PF_ERR_INVALID,
                "pf_lsq_covariance: %d residuals for %d parameters: no degrees of freedom "
                "(expected m > n)", m, n);
  for (int i = 0; i < n; ++i)
    if (!std::isfinite(x[i]))
      return fail(p, err, PF_ERR_INVALID, "pf_lsq_covariance: x[%d] = %g is not finite", i, x[i]);

  std::vector<double> xw(x, x + n), r(static_cast<size_t>(m));
  if (p->f(xw.data(), r.data(), p->user) != 0)
    return fail(p, err, PF_ERR_INVALID, "pf_lsq_covariance: the residual function failed at x");
  double ssr = 0;
  for (int i = 0; i < m; ++i) {
    if (!std::isfinite(r[i]))
      return fail(p, err, PF_ERR_INVALID, "pf_lsq_covariance: residual r[%d] = %g is not finite",
                  i, r[i]);
    ssr += r[i] * r[i];
  }
  const double s2 = ssr / (m - n);

  // No bounds: the unconstrained covariance at x (documented in pf_lsq.h).
  ceres::Problem problem;
  pf_lsq_options oc = o;
  if (!o.cov_apply_loss) oc.loss = PF_LSQ_LOSS_NONE;
  problem.AddResidualBlock(new ShimCost(p, oc, nullptr), nullptr, xw.data());

  // Our own rank test on the very Jacobian Ceres will use (Ceres would LOG(ERROR)).
  ceres::Problem::EvaluateOptions eo;
  eo.num_threads = o.num_threads;
  ceres::CRSMatrix crs;
  double cost = 0;
  if (!problem.Evaluate(eo, &cost, nullptr, nullptr, &crs))
    return fail(p, err, PF_ERR_INVALID,
                "pf_lsq_covariance: residual/Jacobian evaluation failed at x");
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(crs.num_rows, crs.num_cols);
  for (int i = 0; i < crs.num_rows; ++i)
    for (int k = crs.rows[i]; k < crs.rows[i + 1]; ++k) J(i, crs.cols[k]) = crs.values[k];
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(J);  // singular values only, sorted decreasing
  const Eigen::VectorXd &sv = svd.singularValues();
  const int drop = o.cov_null_space_rank < 0 ? 0 : std::min(o.cov_null_space_rank, n - 1);
  const double smax = sv(0), skeep = sv(n - 1 - drop);
  const double rcond = smax > 0 ? (skeep / smax) * (skeep / smax) : 0.0;
  if (!(rcond >= o.cov_min_rcond) || !(smax > 0))
    return fail(p, err, PF_ERR_INVALID,
                "pf_lsq_covariance: the Jacobian is rank deficient at x: reciprocal condition "
                "number (s_%d/s_max)^2 = %.3g < cov_min_rcond = %.3g (s_max = %.3g); "
                "the parameters are not all identifiable",
                n - drop, rcond, o.cov_min_rcond, smax);

  ceres::Covariance::Options copt;
  copt.algorithm_type = ceres::DENSE_SVD;
  // Half our threshold: we already passed the test above, so a last-bit difference
  // between the two SVDs can neither make Ceres fail (and log) nor truncate silently.
  copt.min_reciprocal_condition_number = 0.5 * o.cov_min_rcond;
  copt.null_space_rank = o.cov_null_space_rank;
  copt.num_threads = o.num_threads;
  copt.apply_loss_function = false;  // the loss is inside ShimCost (see Loss)
  ceres::Covariance covariance(copt);
  std::vector<const double *> blocks{xw.data()};
  if (!covariance.Compute(blocks, &problem))
    return fail(p, err, PF_ERR_INVALID,
                "pf_lsq_covariance: ceres::Covariance::Compute failed (rank deficient J)");
  std::vector<double> c(static_cast<size_t>(n) * n);
  if (!covariance.GetCovarianceBlock(xw.data(), xw.data(), c.data()))
    return fail(p, err, PF_ERR_INTERNAL, "pf_lsq_covariance: GetCovarianceBlock failed");
  for (double &v : c) v *= s2;
  if (!all_finite(c.data(), static_cast<long>(c.size())))
    return fail(p, err, PF_ERR_INVALID, "pf_lsq_covariance: non-finite covariance entry");
  std::copy(c.begin(), c.end(), cov);
  if (s2_out) *s2_out = s2;
  succeed(p, err);
  return PF_OK;
}

}  // namespace

extern "C" {

void pf_lsq_default_options(pf_lsq_options *o) {
  if (!o) return;
  std::memset(o, 0, sizeof *o);
  o->trust_region = PF_LSQ_LEVENBERG_MARQUARDT;
  o->dogleg_type = PF_LSQ_DOGLEG_TRADITIONAL;
  o->linear_solver = PF_LSQ_DENSE_QR;
  o->max_iterations = 100;
  o->max_time_s = 1e9;
  // The following are Ceres 2.1's own defaults.
  o->function_tolerance = 1e-6;
  o->gradient_tolerance = 1e-10;
  o->parameter_tolerance = 1e-8;
  o->initial_trust_region_radius = 1e4;
  o->max_trust_region_radius = 1e16;
  o->min_trust_region_radius = 1e-32;
  o->min_relative_decrease = 1e-3;
  o->min_lm_diagonal = 1e-6;
  o->max_lm_diagonal = 1e32;
  o->max_consecutive_invalid_steps = 5;
  o->use_nonmonotonic_steps = 0;
  o->max_consecutive_nonmonotonic_steps = 5;
  o->jacobi_scaling = 1;
  o->num_threads = 1;
  o->bound_line_search_iterations = 0;
  o->diff_method = PF_LSQ_DIFF_CENTRAL;
  o->diff_relative_step = 1e-6;
  o->ridders_initial_step = 1e-2;
  o->loss = PF_LSQ_LOSS_NONE;
  o->loss_scale = 1.0;
  o->iter_cb = nullptr;
  o->iter_user = nullptr;
  o->cov_min_rcond = 1e-14;
  o->cov_null_space_rank = -1;
  o->cov_apply_loss = 1;
}

pf_lsq *pf_lsq_create(int n_params, int n_residuals, pf_lsq_residual_fn f, void *user) {
  if (n_params < 1 || n_residuals < 1 || !f) return nullptr;
  try {
    auto *p = new pf_lsq;
    p->n = n_params;
    p->m = n_residuals;
    p->f = f;
    p->user = user;
    p->lo.assign(n_params, -HUGE_VAL);
    p->hi.assign(n_params, HUGE_VAL);
    pf_lsq_default_options(&p->opt);
    return p;
  } catch (...) {
    return nullptr;
  }
}

void pf_lsq_destroy(pf_lsq *p) { delete p; }

pf_status pf_lsq_set_jacobian_lazy(pf_lsq *p, int lazy) {
  if (!p) return PF_ERR_INVALID;
  p->lazy_jacobian = lazy != 0;
  return PF_OK;
}

pf_status pf_lsq_set_jacobian(pf_lsq *p, pf_lsq_jacobian_fn j) {
  if (!p) return PF_ERR_INVALID;
  p->jac = j;
  p->msg[0] = '\0';
  return PF_OK;
}

pf_status pf_lsq_set_bounds(pf_lsq *p, const double *lo, const double *hi) {
  if (!p) return PF_ERR_INVALID;
  for (int i = 0; i < p->n; ++i) {
    const double l = lo ? lo[i] : -HUGE_VAL, h = hi ? hi[i] : HUGE_VAL;
    if (std::isnan(l) || std::isnan(h) || l > h || l == HUGE_VAL || h == -HUGE_VAL)
      return fail(p, nullptr, PF_ERR_INVALID,
                  "pf_lsq_set_bounds: bounds of x[%d] are [%g, %g], expected lo <= hi, "
                  "no NaN, lo < +inf, hi > -inf",
                  i, l, h);
  }
  for (int i = 0; i < p->n; ++i) {
    p->lo[i] = lo ? lo[i] : -HUGE_VAL;
    p->hi[i] = hi ? hi[i] : HUGE_VAL;
  }
  p->msg[0] = '\0';
  return PF_OK;
}

pf_status pf_lsq_set_options(pf_lsq *p, const pf_lsq_options *o) {
  if (!p || !o) return p ? fail(p, nullptr, PF_ERR_INVALID, "pf_lsq_set_options: o is NULL")
                         : PF_ERR_INVALID;
  try {
    std::string why;
    if (!check_options(*o, &why))
      return fail(p, nullptr, PF_ERR_INVALID, "pf_lsq_set_options: %s", why.c_str());
  } catch (...) {
    return fail(p, nullptr, PF_ERR_INTERNAL, "pf_lsq_set_options: unexpected exception");
  }
  p->opt = *o;
  p->msg[0] = '\0';
  return PF_OK;
}

pf_status pf_lsq_solve(pf_lsq *p, const pf_lsq_options *o, double *x, pf_lsq_summary *s,
                 pf_error *err) {
  clear_summary(s);
  if (!p) return pf_seterr(err, PF_ERR_INVALID, "pf_lsq_solve: p is NULL");
  if (!x) return fail(p, err, PF_ERR_INVALID, "pf_lsq_solve: x is NULL");
  try {
    return solve_impl(p, o, x, s, err);
  } catch (const std::bad_alloc &) {
    return fail(p, err, PF_ERR_NOMEM, "pf_lsq_solve: out of memory");
  } catch (const std::exception &e) {
    return fail(p, err, PF_ERR_INTERNAL, "pf_lsq_solve: unexpected exception: %s", e.what());
  } catch (...) {
    return fail(p, err, PF_ERR_INTERNAL, "pf_lsq_solve: unexpected exception");
  }
}

pf_status pf_lsq_covariance(pf_lsq *p, const double *x, double *cov, double *s2_out,
                      pf_error *err) {
  if (!p) return pf_seterr(err, PF_ERR_INVALID, "pf_lsq_covariance: p is NULL");
  if (!x || !cov) return fail(p, err, PF_ERR_INVALID, "pf_lsq_covariance: x or cov is NULL");
  try {
    return covariance_impl(p, x, cov, s2_out, err);
  } catch (const std::bad_alloc &) {
    return fail(p, err, PF_ERR_NOMEM, "pf_lsq_covariance: out of memory");
  } catch (const std::exception &e) {
    return fail(p, err, PF_ERR_INTERNAL, "pf_lsq_covariance: unexpected exception: %s",
                e.what());
  } catch (...) {
    return fail(p, err, PF_ERR_INTERNAL, "pf_lsq_covariance: unexpected exception");
  }
}

const char *pf_lsq_errmsg(const pf_lsq *p) { return p ? p->msg : kEmpty; }

const char *pf_lsq_termination_name(int t) {
  switch (t) {
    case PF_LSQ_CONVERGENCE: return "CONVERGENCE";
    case PF_LSQ_NO_CONVERGENCE: return "NO_CONVERGENCE";
    case PF_LSQ_FAILURE: return "FAILURE";
    case PF_LSQ_USER_SUCCESS: return "USER_SUCCESS";
    case PF_LSQ_USER_FAILURE: return "USER_FAILURE";
    default: return "UNKNOWN";
  }
}

}  // extern "C"
