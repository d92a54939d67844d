// Bounded multi-start + local derivative-free minimisation over NLopt's C API; see optimize.hpp.
#include "rovlab/core/ident/optimize.hpp"

#include <nlopt.h>

#include <Eigen/Dense>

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
// the search box mapped onto the unit cube, where both searches work: x = lower + z .* width
struct UnitBox {
  VecX lower, width;
  void set_box(const VecX& lo, const VecX& hi) {
    lower = lo;
    width = hi - lo;
  }
  VecX to_unit(const VecX& x) const { return ((x - lower).cwiseQuotient(width)).cwiseMax(0.0).cwiseMin(1.0); }
  VecX unscale(const VecX& z) const { return lower + z.cwiseProduct(width); }
};

struct Scaled : UnitBox {
  const Objective* f = nullptr;
  const std::function<void()>* interrupt = nullptr;  // OptimOptions::interrupt (may be empty)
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
    if (*s->interrupt) (*s->interrupt)();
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

// one Levenberg-Marquardt search in unit-box coordinates from z0 with a budget of evals
struct Lsq : UnitBox {
  const Residuals* f = nullptr;
  const std::function<void()>* interrupt = nullptr;  // OptimOptions::interrupt (may be empty)
  int evaluations = 0;

  // cost of z, residuals into r; a non-finite residual makes the point infeasible (+inf)
  double eval(const VecX& z, VecX& r) {
    if (*interrupt) (*interrupt)();
    (*f)(unscale(z), r);
    ++evaluations;
    const double c = r.squaredNorm();
    return std::isfinite(c) ? c : std::numeric_limits<double>::infinity();
  }
};

LocalMinimum lm_search(Lsq& s, const VecX& z0, int evals, const OptimOptions& o) {
  const Eigen::Index n = z0.size();
  const int before = s.evaluations;
  LocalMinimum m;
  m.start = s.unscale(z0);
  VecX z = z0, r, rt;
  double cost = s.eval(z, r);
  m.nlopt_status = NLOPT_MAXEVAL_REACHED;
  double lambda = 1e-3;
  Eigen::MatrixXd J(r.size(), n);
  const double fd = 1e-6;  // forward-difference step in the unit box
  bool need_jacobian = true;
  Eigen::MatrixXd A;
  VecX g;
  while (std::isfinite(cost)) {
    if (need_jacobian) {
      if (s.evaluations - before + n > evals) break;
      // the Jacobian by forward differences, stepping inwards at an upper bound
      for (Eigen::Index k = 0; k < n; ++k) {
        VecX zk = z;
        const double step = z(k) + fd <= 1.0 ? fd : -fd;
        zk(k) += step;
        s.eval(zk, rt);
        J.col(k) = (rt - r) / step;
      }
      if (!J.allFinite()) {
        m.nlopt_status = NLOPT_FAILURE;
        break;
      }
      A = J.transpose() * J;
      g = J.transpose() * r;
      need_jacobian = false;
    }
    // the projected gradient: a coordinate on its bound with the gradient pushing outwards is fixed
    std::vector<bool> free(std::size_t(n), true);
    double pg = 0;
    for (Eigen::Index k = 0; k < n; ++k) {
      if ((z(k) <= 0.0 && g(k) > 0) || (z(k) >= 1.0 && g(k) < 0)) free[std::size_t(k)] = false;
      else pg = std::max(pg, std::abs(g(k)));
    }
    if (pg <= 1e-14 * std::max(1.0, cost)) {
      m.nlopt_status = NLOPT_SUCCESS;
      break;
    }
    if (s.evaluations - before + 1 > evals) break;
    // the damped normal equations on the free coordinates (Marquardt's scaling by diag(A))
    Eigen::MatrixXd Af = A;
    VecX gf = g;
    for (Eigen::Index k = 0; k < n; ++k) {
      if (!free[std::size_t(k)]) {
        Af.row(k).setZero(), Af.col(k).setZero(), Af(k, k) = 1.0, gf(k) = 0.0;
      } else {
        Af(k, k) += lambda * std::max(A(k, k), 1e-12 * std::max(1.0, A.diagonal().maxCoeff()));
      }
    }
    const VecX dz = -Af.ldlt().solve(gf);
    const VecX zt = (z + dz).cwiseMax(0.0).cwiseMin(1.0);
    const double step = (zt - z).cwiseAbs().maxCoeff();
    const double ct = s.eval(zt, rt);
    if (ct < cost) {
      const double drop = (cost - ct) / std::max(cost, 1e-300);
      z = zt, r = rt, cost = ct;
      lambda = std::max(1e-9, lambda / 3.0);
      need_jacobian = true;
      if (step < o.xtol) {
        m.nlopt_status = NLOPT_XTOL_REACHED;
        break;
      }
      if (drop < o.ftol_rel) {
        m.nlopt_status = NLOPT_FTOL_REACHED;
        break;
      }
    } else {
      // a step that does not lower the cost: damp harder; a vanishing one means we are there
      if (step < 1e-3 * o.xtol) {
        m.nlopt_status = NLOPT_XTOL_REACHED;
        break;
      }
      lambda *= 4.0;
      if (lambda > 1e12) {
        m.nlopt_status = NLOPT_ROUNDOFF_LIMITED;
        break;
      }
    }
    if (o.stopval >= 0 && cost <= o.stopval) {
      m.nlopt_status = NLOPT_STOPVAL_REACHED;
      break;
    }
  }
  m.x = s.unscale(z);
  m.cost = cost;
  m.evaluations = s.evaluations - before;
  m.converged = is_converged(nlopt_result(m.nlopt_status)) || m.nlopt_status == NLOPT_ROUNDOFF_LIMITED;
  return m;
}

void check_box(const VecX& x0, const VecX& lower, const VecX& upper) {
  const Eigen::Index n = x0.size();
  if (n == 0 || lower.size() != n || upper.size() != n)
    throw std::invalid_argument("minimize: start and bounds must have the same, non-zero size");
  for (Eigen::Index i = 0; i < n; ++i)
    if (!(lower(i) < upper(i)) || !std::isfinite(lower(i)) || !std::isfinite(upper(i)))
      throw std::invalid_argument("minimize: bound " + std::to_string(i) + " is empty or not finite");
}

// the unit-box point of multi-start k >= 1: the caller's k-th extra start (`more`, in the
// parameters' units), else a uniform draw
template <class ToUnit>
VecX start_point(int k, const std::vector<VecX>& more, Eigen::Index n, const ToUnit& to_unit, Rng& rng) {
  if (std::size_t(k - 1) < more.size()) {
    if (more[std::size_t(k - 1)].size() != n) throw std::invalid_argument("minimize: a start of the wrong size");
    return to_unit(more[std::size_t(k - 1)]);
  }
  VecX z(n);
  for (Eigen::Index i = 0; i < n; ++i) z(i) = rng.uniform();
  return z;
}

// the final polish of the best basin: its point when no worse, its convergence either way
void take_polished(LocalMinimum& fin, const LocalMinimum& polished) {
  if (polished.cost <= fin.cost) fin.x = polished.x, fin.cost = polished.cost;
  fin.converged = polished.converged;
  fin.nlopt_status = polished.nlopt_status;
}

// the result of both minimisers: the final minimum's point, cost, convergence and status
OptimResult finished(OptimResult& out, const LocalMinimum& fin, int evaluations) {
  out.x = fin.x;
  out.cost = fin.cost;
  out.converged = fin.converged;
  out.message = nlopt_status_text(fin.nlopt_status);
  out.evaluations = evaluations;
  return out;
}

}  // namespace

OptimResult minimize_least_squares(const Residuals& f, const VecX& x0, const VecX& lower, const VecX& upper,
                                   const OptimOptions& o, const std::vector<VecX>& more) {
  check_box(x0, lower, upper);
  const Eigen::Index n = x0.size();
  Lsq s;
  s.f = &f;
  s.interrupt = &o.interrupt;
  s.set_box(lower, upper);
  auto to_unit = [&](const VecX& x) { return s.to_unit(x); };
  OptimResult out;
  const int starts = std::max(1, o.starts);
  out.minima.push_back(lm_search(s, to_unit(x0), starts > 1 ? o.start_evals : o.local_evals, o));
  Rng rng(o.seed);
  for (int k = 1; k < starts; ++k) {
    out.minima.push_back(lm_search(s, start_point(k, more, n, to_unit, rng), o.start_evals, o));
  }
  out.chosen = 0;
  for (int k = 1; k < int(out.minima.size()); ++k)
    if (out.minima[std::size_t(k)].cost < out.minima[std::size_t(out.chosen)].cost) out.chosen = k;
  LocalMinimum fin = out.minima[std::size_t(out.chosen)];
  // polish the best basin unless its search already converged
  if (starts > 1 && !fin.converged) {
    const LocalMinimum polished = lm_search(s, to_unit(fin.x), o.local_evals, o);
    take_polished(fin, polished);
  }
  return finished(out, fin, s.evaluations);
}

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
  check_box(x0, lower, upper);

  Scaled s;
  s.f = &f;
  s.interrupt = &o.interrupt;
  s.set_box(lower, upper);
  auto to_unit = [&](const VecX& x) { return s.to_unit(x); };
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
      out.minima.push_back(search(s, NLOPT_LN_BOBYQA, start_point(k, more, n, to_unit, rng), o.start_evals, o));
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
    take_polished(fin, polished);
  }
  return finished(out, fin, s.evaluations);
}

}  // namespace rovlab::ident
