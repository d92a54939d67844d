// Bounded multi-start + local derivative-free minimisation over NLopt's C API; see optimize.hpp.
#include "rovlab/core/ident/optimize.hpp"

#include <nlopt.h>

#include <algorithm>
#include <cmath>
#include <exception>
#include <limits>
#include <memory>
#include <stdexcept>

#include "rovlab/core/disturbance.hpp"

namespace rovlab::ident {
namespace {

// the objective seen by NLopt: unit-box coordinates -> cost; an exception of f is kept and the
// search is stopped (an exception must not cross the C library)
struct Scaled {
  const Objective* f = nullptr;
  VecX lower, width;
  nlopt_opt opt = nullptr;
  int evaluations = 0;
  double best = std::numeric_limits<double>::infinity();
  VecX best_x;
  std::exception_ptr error;

  VecX unscale(const double* z, unsigned n) const {
    VecX x(n);
    for (unsigned i = 0; i < n; ++i) x(i) = lower(i) + z[i] * width(i);
    return x;
  }
};

double scaled_objective(unsigned n, const double* z, double* /*grad*/, void* data) {
  auto* s = static_cast<Scaled*>(data);
  if (s->error) return 0.0;
  const VecX x = s->unscale(z, n);
  double c = 0.0;
  try {
    c = (*s->f)(x);
  } catch (...) {
    s->error = std::current_exception();
    nlopt_force_stop(s->opt);
    return 0.0;
  }
  ++s->evaluations;
  // a non-finite cost is "infeasible here": the search keeps going, away from it
  if (!std::isfinite(c)) c = std::numeric_limits<double>::max();
  if (c < s->best) {
    s->best = c;
    s->best_x = x;
  }
  return c;
}

struct OptDeleter {
  void operator()(nlopt_opt o) const { nlopt_destroy(o); }
};
using OptHandle = std::unique_ptr<std::remove_pointer_t<nlopt_opt>, OptDeleter>;

bool is_converged(nlopt_result r) {
  return r == NLOPT_SUCCESS || r == NLOPT_FTOL_REACHED || r == NLOPT_XTOL_REACHED ||
         r == NLOPT_STOPVAL_REACHED;
}

// one search with algorithm alg from z0 (unit box) with budget evals
LocalMinimum search(Scaled& s, nlopt_algorithm alg, const VecX& z0, int evals, const OptimOptions& o) {
  const unsigned n = unsigned(z0.size());
  OptHandle opt(nlopt_create(alg, n));
  if (!opt) throw std::runtime_error("NLopt could not create an optimiser");
  s.opt = opt.get();
  s.best = std::numeric_limits<double>::infinity();
  const int evals_before = s.evaluations;
  std::vector<double> lo(n, 0.0), hi(n, 1.0), z(z0.data(), z0.data() + n);
  nlopt_set_lower_bounds(opt.get(), lo.data());
  nlopt_set_upper_bounds(opt.get(), hi.data());
  nlopt_set_min_objective(opt.get(), scaled_objective, &s);
  nlopt_set_maxeval(opt.get(), evals);
  nlopt_set_xtol_abs1(opt.get(), o.xtol);
  nlopt_set_ftol_rel(opt.get(), o.ftol_rel);
  nlopt_set_initial_step1(opt.get(), o.initial_step);
  if (o.stopval >= 0) nlopt_set_stopval(opt.get(), o.stopval);
  double fmin = 0.0;
  const nlopt_result r = nlopt_optimize(opt.get(), z.data(), &fmin);
  s.opt = nullptr;
  if (s.error) std::rethrow_exception(s.error);
  LocalMinimum m;
  m.start = s.unscale(z0.data(), n);
  // NLopt returns its best point; keep ours when the search stopped abnormally
  m.x = std::isfinite(s.best) ? s.best_x : m.start;
  m.cost = std::isfinite(s.best) ? s.best : std::numeric_limits<double>::infinity();
  m.evaluations = s.evaluations - evals_before;
  m.nlopt_status = int(r);
  m.converged = is_converged(r);
  return m;
}

}  // namespace

std::string nlopt_status_text(int status) {
  switch (status) {
    case NLOPT_SUCCESS: return "converged";
    case NLOPT_STOPVAL_REACHED: return "reached the stop value";
    case NLOPT_FTOL_REACHED: return "converged (cost tolerance)";
    case NLOPT_XTOL_REACHED: return "converged (parameter tolerance)";
    case NLOPT_MAXEVAL_REACHED: return "did not converge: evaluation budget exhausted";
    case NLOPT_MAXTIME_REACHED: return "did not converge: time budget exhausted";
    case NLOPT_FAILURE: return "failed (generic NLopt failure)";
    case NLOPT_INVALID_ARGS: return "failed: invalid arguments (bounds or start)";
    case NLOPT_OUT_OF_MEMORY: return "failed: out of memory";
    case NLOPT_ROUNDOFF_LIMITED: return "stopped: round-off limited";
    case NLOPT_FORCED_STOP: return "stopped by the objective";
    default: return "unknown NLopt status " + std::to_string(status);
  }
}

OptimResult minimize(const Objective& f, const VecX& x0, const VecX& lower, const VecX& upper,
                     const OptimOptions& o, const std::vector<VecX>& more) {
  const Eigen::Index n = x0.size();
  if (n == 0 || lower.size() != n || upper.size() != n)
    throw std::invalid_argument("minimize: start and bounds must have the same, non-zero size");
  for (Eigen::Index i = 0; i < n; ++i)
    if (!(lower(i) < upper(i)) || !std::isfinite(lower(i)) || !std::isfinite(upper(i)))
      throw std::invalid_argument("minimize: bound " + std::to_string(i) + " is empty or not finite");

  Scaled s;
  s.f = &f;
  s.lower = lower;
  s.width = upper - lower;
  auto to_unit = [&](const VecX& x) { return VecX(((x - lower).cwiseQuotient(s.width)).cwiseMax(0.0).cwiseMin(1.0)); };
  const VecX z_seed = to_unit(x0);

  // multi-start stage: the seed first, then seeded uniform points in the box (or DIRECT-L)
  OptimResult out;
  const int starts = std::max(1, o.starts);
  out.minima.push_back(search(s, NLOPT_LN_BOBYQA, z_seed, starts > 1 ? o.start_evals : o.local_evals, o));
  if (o.global_direct && starts > 1) {
    LocalMinimum g = search(s, NLOPT_GN_DIRECT_L, z_seed, o.start_evals * (starts - 1), o);
    g.converged = true;  // a global scan has no convergence of its own; the local stage decides
    out.minima.push_back(g);
  } else {
    Rng rng(o.seed);
    for (int k = 1; k < starts; ++k) {
      VecX z(n);
      if (std::size_t(k - 1) < more.size()) {
        if (more[std::size_t(k - 1)].size() != n) throw std::invalid_argument("minimize: a start of the wrong size");
        z = to_unit(more[std::size_t(k - 1)]);
      } else {
        for (Eigen::Index i = 0; i < n; ++i) z(i) = rng.uniform();
      }
      out.minima.push_back(search(s, NLOPT_LN_BOBYQA, z, o.start_evals, o));
    }
  }
  out.chosen = 0;
  for (int k = 1; k < int(out.minima.size()); ++k)
    if (out.minima[k].cost < out.minima[out.chosen].cost) out.chosen = k;

  // local stage: polish the best basin to convergence
  LocalMinimum fin = out.minima[out.chosen];
  if (starts > 1) {
    const VecX z = to_unit(fin.x);
    LocalMinimum polished = search(s, NLOPT_LN_BOBYQA, z, o.local_evals, o);
    if (polished.cost <= fin.cost) {
      fin.x = polished.x;
      fin.cost = polished.cost;
    }
    fin.converged = polished.converged;
    fin.nlopt_status = polished.nlopt_status;
  }
  out.x = fin.x;
  out.cost = fin.cost;
  out.converged = fin.converged;
  out.message = nlopt_status_text(fin.nlopt_status);
  out.evaluations = s.evaluations;
  return out;
}

}  // namespace rovlab::ident
