// Bounded derivative-free minimisation for identification (NLopt, C API): a multi-start stage
// (short local searches from the seed and from seeded points spread over the bounds), then a
// local stage that polishes the best of them to convergence. Every local minimum found is kept,
// so a caller can report which one was taken and whether the seed's own basin was a worse one.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace rovlab::ident {

using VecX = Eigen::VectorXd;

// the objective: parameters -> cost (finite; +inf is taken as "infeasible here")
using Objective = std::function<double(const VecX&)>;

struct OptimOptions {
  int starts = 3;                 // multi-start points, the seed included (1: local only)
  int start_evals = 60;           // evaluation budget of each multi-start search
  int local_evals = 400;          // evaluation budget of the final local stage
  double xtol = 1e-4;             // stop when a step changes every scaled coordinate by less
  double ftol_rel = 1e-7;         // ... or the cost by less than this fraction
  double initial_step = 0.05;     // first step of the local method, as a fraction of each bound width
  std::uint64_t seed = 1;         // for the spread of the starting points
  bool global_direct = false;     // use NLopt's DIRECT-L (global) instead of random starts
  double stopval = -1.0;          // a cost at or below this counts as converged (< 0: none)
  // called before every evaluation of the objective (or the residuals): an exception it throws
  // stops the search at once and is rethrown, as one of f's is (a caller's time limit or cancel)
  std::function<void()> interrupt{};
};

// one local search: where it started, where it ended, and how
struct LocalMinimum {
  VecX start;
  VecX x;
  double cost = 0;
  int evaluations = 0;
  int nlopt_status = 0;   // nlopt_result of the search
  bool converged = false; // stopped on a tolerance, not on the budget or an error
};

struct OptimResult {
  VecX x;                 // best point found
  double cost = 0;        // its cost
  bool converged = false; // the final local stage stopped on a tolerance
  std::string message;    // how the final stage ended, in words
  int evaluations = 0;    // objective evaluations in all stages
  std::vector<LocalMinimum> minima;  // the multi-start searches, in order (minima[0]: from the seed)
  int chosen = 0;         // index into minima of the basin the final stage polished
};

// minimise f over lower <= x <= upper starting from x0 (clamped into the bounds), then from the
// `more` starting points, then from seeded random ones, o.starts in all. The search runs in
// coordinates scaled to the unit box, so parameters of very different size (K_I ~ 0.01, K_P ~ 1)
// are treated alike. An exception thrown by f stops the search and is rethrown.
OptimResult minimize(const Objective& f, const VecX& x0, const VecX& lower, const VecX& upper,
                     const OptimOptions& o = {}, const std::vector<VecX>& more = {});

// residuals of a least-squares problem: parameters -> r (cost = |r|^2; same size at every call)
using Residuals = std::function<void(const VecX& x, VecX& r)>;

// Bounded Levenberg-Marquardt on a least-squares problem, with the multi-start of minimize():
// from x0, the `more` points and seeded random ones (o.starts in all), each search with a budget of
// o.start_evals residual evaluations, then the best polished with o.local_evals. The Jacobian is by
// forward differences in unit-box coordinates (p evaluations per iteration), steps are projected
// onto the bounds (a coordinate pressed against its bound drops out of the step), and a search is
// converged when a step changes every unit-box coordinate by less than o.xtol, or the cost by less
// than o.ftol_rel relatively, or the projected gradient vanishes; never when its budget runs out.
// Converges in a few iterations where derivative-free searches need hundreds of evaluations.
OptimResult minimize_least_squares(const Residuals& f, const VecX& x0, const VecX& lower, const VecX& upper,
                                   const OptimOptions& o = {}, const std::vector<VecX>& more = {});

// text for an nlopt_result code
std::string nlopt_status_text(int status);

}  // namespace rovlab::ident
