// The stages of the time-domain output-error fit; see time_domain_stages.hpp. The noise model and
// the residual statistics (AR fits, whitening, Ljung-Box, covariance) are in time_domain_noise.cpp.
#include "time_domain_stages.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>

namespace rovlab::ident::stages {
namespace {

constexpr const char* kModeName[3] = {"x", "y", "psi"};

double sum_sq(const std::vector<double>& r) {
  double c = 0;
  for (double v : r) c += v * v;
  return c;
}

}  // namespace

void OutputErrorProblem::simulate(const PidParams& p, Plant plant, unsigned simulated) {
  ++evaluations;
  // the model only as far as the fit needs it: the window's end
  if (plant == Plant::kNonlinear) nonlinear->simulate(p, data, ne);
  else linear->simulate(p, data, simulated, ne);
}

double OutputErrorProblem::cost(const PidParams& p, Plant plant, unsigned simulated, unsigned modes) {
  simulate(p, plant, simulated);
  residuals(run, data, modes, nb, ne, w, r);
  return sum_sq(r);
}

void check_options(const TimeDomainOptions& o) {
  using K = IdentError::Kind;
  if ((o.modes & kAllModes) == 0) throw IdentError(K::kBadOption, "no mode to identify");
  if (o.plant == Plant::kNonlinear && o.filter.cutoff_hz > 0)
    throw IdentError(K::kBadOption, "the low-pass reference filter is available with the linear plant only");
  if (o.lag < 0 || o.lag > 2) throw IdentError(K::kBadOption, "the neuromuscular lag is of order 0, 1 or 2");
  if (!(o.pe_band_hz >= 0) || !std::isfinite(o.pe_band_hz))
    throw IdentError(K::kBadOption, "the prediction-error stage's band must be 0 (all of it) or a positive frequency");
  if (o.plant == Plant::kNonlinear && o.lag != 0)
    throw IdentError(K::kBadOption, "the neuromuscular-lag structures are fitted on the linear plant only");
}

Vec3 mode_weights(const PreparedRun& run, int nb, int ne) {
  Vec3 sum = Vec3::Zero(), sq = Vec3::Zero();
  for (int n = nb; n < ne; ++n) {
    const Sample& s = run.samples[std::size_t(n)];
    // the tracking error eta - eta_h,r
    const Vec3 e = table_units(run.pose(n)) - table_units(s.eta_hr);
    sum += e;
    sq += e.cwiseProduct(e);
  }
  const double k = double(ne - nb);
  Vec3 var = sq / k - (sum / k).cwiseProduct(sum / k);
  const Vec3 floor(1e-6, 1e-6, 1e-2);
  return var.cwiseMax(floor).cwiseInverse();
}

void residuals(const PreparedRun& run, const LoopData& d, unsigned modes, int nb, int ne, const Vec3& w,
               std::vector<double>& r) {
  r.clear();
  for (int i = 0; i < 3; ++i) {
    if (!(modes & mode_bit(i))) continue;
    const double sw = std::sqrt(w(i));
    for (int n = nb; n < ne; ++n)
      r.push_back(sw * (table_units(run.pose(n))(i) - table_units(d.pose[std::size_t(n)])(i)));
  }
}

ParamLayout free_parameters(const TimeDomainOptions& o, double video_delay) {
  ParamLayout layout;
  layout.modes = o.modes & kAllModes;
  layout.delay = o.estimate_delays;
  layout.prediction = o.estimate_delays && !o.tie_prediction;
  layout.feedforward_gain = o.estimate_feedforward_gain && o.base.feedforward;
  layout.lag = o.lag;
  layout.video_delay = video_delay;
  layout.fixed_derivative = o.fixed_derivative & layout.modes;
  return layout;
}

void seed_lag(PidParams& seed, const TimeDomainOptions& o, double video_delay) {
  seed.lag = o.lag;
  if (o.lag == 2) seed.omega_nm = 6.0, seed.zeta_nm = 0.7;
  // the delay less the lag's low-frequency equivalent: T_n, or 2 zeta / omega
  if (o.lag && o.estimate_delays) {
    const double eq = o.lag == 1 ? seed.T_n : 2.0 * seed.zeta_nm / seed.omega_nm;
    seed.T_dh = std::max(o.bounds.T_dh_lo, seed.T_dh - eq);
    // T^ = T_d + T_dh (§2.5)
    if (o.tie_prediction) seed.T_hat = video_delay + seed.T_dh;
  }
}

OptimOptions fit_options(const TimeDomainOptions& o, int window_ticks) {
  OptimOptions optim = o.optim;
  if (o.lag) optim.starts = std::max(optim.starts, 6);
  if (optim.stopval < 0) optim.stopval = 1e-12 * double(window_ticks);
  return optim;
}

namespace {

// minimise J(theta) over the parameters of `lay` (the rest from base) on one plant
OptimResult fit(OutputErrorProblem& pb, const ParamLayout& lay, const VecX& start, const VecX& l, const VecX& u,
                Plant plant, unsigned simulated, const OptimOptions& opt, const PidParams& base) {
  Objective f = [&](const VecX& x) { return pb.cost(lay.unpack(x, base), plant, simulated, lay.modes); };
  return minimize(f, start, l, u, opt);
}

}  // namespace

OptimResult fit_joint(OutputErrorProblem& pb, const ParamLayout& layout, const VecX& x0, const VecX& lo,
                      const VecX& hi, const OptimOptions& optim, const PidParams& seed, PidParams& best) {
  OptimResult res = fit(pb, layout, x0, lo, hi, Plant::kLinear, kAllModes, optim, seed);
  best = layout.unpack(res.x, seed);
  return res;
}

OptimResult fit_per_mode(OutputErrorProblem& pb, const ParamLayout& layout, const ParamBounds& bounds,
                         const VecX& lo, const VecX& hi, const OptimOptions& optim, PidParams& best) {
  OptimResult res;
  res.converged = true;
  for (int i = 0; i < 3; ++i) {
    if (!(layout.modes & mode_bit(i))) continue;
    // mode i's gains (and g, the lag), its delay held
    ParamLayout one;
    one.modes = mode_bit(i);
    one.feedforward_gain = layout.feedforward_gain;
    one.lag = layout.lag;
    one.video_delay = layout.video_delay;
    one.fixed_derivative = layout.fixed_derivative;
    VecX l1, u1;
    one.bounds(bounds, l1, u1);
    const OptimResult r1 =
        fit(pb, one, one.pack(best).cwiseMax(l1).cwiseMin(u1), l1, u1, Plant::kLinear, mode_bit(i), optim, best);
    best = one.unpack(r1.x, best);
    res.converged = res.converged && r1.converged;
    res.evaluations += r1.evaluations;
    for (const auto& m : r1.minima) res.minima.push_back(m);
    if (!r1.converged) res.message = std::string("mode ") + kModeName[i] + ": " + r1.message;
  }
  // the delays polished jointly, every mode simulated
  if (layout.delay) {
    OptimOptions polish = optim;
    polish.starts = 1;
    const OptimResult r2 = fit(pb, layout, layout.pack(best), lo, hi, Plant::kLinear, kAllModes, polish, best);
    best = layout.unpack(r2.x, best);
    res.converged = res.converged && r2.converged;
    res.evaluations += r2.evaluations;
    if (!r2.converged) res.message = "delay polish: " + r2.message;
  }
  if (res.message.empty()) res.message = "converged";
  return res;
}

void fit_nonlinear_local(OutputErrorProblem& pb, const ParamLayout& layout, const VecX& x0, const VecX& lo,
                         const VecX& hi, const OptimOptions& optim, int evals, const PidParams& seed,
                         PidParams& best, OptimResult& res) {
  OptimOptions nl = optim;
  nl.starts = 1;
  nl.initial_step = 0.01;
  nl.local_evals = evals;
  Objective f = [&](const VecX& xv) {
    return pb.cost(layout.unpack(xv, seed), Plant::kNonlinear, kAllModes, layout.modes);
  };
  VecX start = layout.pack(best);
  if (f(x0) < f(start)) start = x0;
  const OptimResult r2 = minimize(f, start, lo, hi, nl);
  best = layout.unpack(r2.x, seed);
  res.converged = res.converged && r2.converged;
  if (!r2.converged) res.message = "nonlinear local stage: " + r2.message;
  res.evaluations += r2.evaluations;
}

bool fit_prediction_error(OutputErrorProblem& pb, const ParamLayout& layout, const ParamBounds& bounds,
                          const OptimOptions& optim, PidParams& best, OptimResult& res, int ar_order[3]) {
  NoiseModel noise;
  bool ran = false;
  OptimOptions pe = optim;
  pe.starts = 1;
  pe.local_evals = 30 * (layout.size() + 1);
  pe.stopval = -1;
  // two passes on the parameters of lay from p, the noise model re-estimated before each
  auto stage = [&](const ParamLayout& lay, PidParams p, OptimResult& last) {
    VecX l, u;
    lay.bounds(bounds, l, u);
    // the whitened residuals under the noise model of the pass
    Residuals fw = [&](const VecX& xv, VecX& r) {
      pb.simulate(lay.unpack(xv, p), Plant::kLinear, kAllModes);
      whitened_residuals(pb.run, pb.data, layout.modes, pb.nb, pb.ne, noise, r);
    };
    for (int pass = 0; pass < 2; ++pass) {
      // a perfect fit leaves nothing to model: the output-error optimum stands
      if (pb.cost(p, Plant::kLinear, kAllModes, layout.modes) <= optim.stopval) break;
      noise = noise_model(pb.run, pb.data, layout.modes, pb.nb, pb.ne);
      noise.band = pb.pe_band;
      last = minimize_least_squares(fw, lay.pack(p), l, u, pe);
      p = lay.unpack(last.x, p);
      res.evaluations += last.evaluations;
      ran = true;
    }
    return p;
  };
  // a fitted delay (and a free prediction) first stays at its output-error estimate and the
  // gains are refined. In the whitened cost the delay lies on a nearly flat ridge with K_D and
  // K_I, along which a free stage drifted it long (+0.01-0.03 s on average, +0.3 s for one
  // remnant seed of 12 for a cost only 7 lower; IDENTIFICATION.md, "Known gaps"). So the delay
  // moves only when the whitened data ask for it: a likelihood-ratio test of the held delay
  // against the free one (both under the free stage's noise model; the whitened cost is
  // chi-squared with unit innovation variance), at the 0.1 % level of chi-squared with one
  // degree of freedom (two with a free prediction). The delay's interval comes from the
  // whitened Jacobian of step 5 either way. Band-limited (pe_band, a person's run), the residuals
  // are the innovations low-passed by L (gain at most 1), and to first order the drop is
  // lambda chi-squared with lambda = a^T L^4 a / a^T L^2 a <= 1: the same threshold, conservative
  ParamLayout held = layout;
  held.delay = false, held.prediction = false;
  OptimResult last;
  best = stage(held, best, last);
  if (ran && (layout.delay || layout.prediction)) {
    const double chi2_999 = layout.delay && layout.prediction ? 13.82 : 10.83;
    OptimResult last_free;
    const PidParams moved = stage(layout, best, last_free);
    Eigen::VectorXd r_held, r_moved;
    pb.simulate(best, Plant::kLinear, kAllModes);
    whitened_residuals(pb.run, pb.data, layout.modes, pb.nb, pb.ne, noise, r_held);
    pb.simulate(moved, Plant::kLinear, kAllModes);
    whitened_residuals(pb.run, pb.data, layout.modes, pb.nb, pb.ne, noise, r_moved);
    if (r_held.squaredNorm() - r_moved.squaredNorm() > chi2_999) best = moved, last = last_free;
  }
  if (ran) {
    res.converged = res.converged && last.converged;
    if (!last.converged) res.message = "prediction-error stage: " + last.message;
    for (int i = 0; i < 3; ++i) ar_order[i] = int(noise.a[i].size());
  }
  return ran;
}

Eigen::MatrixXd difference_jacobian(const Residuals& f, const VecX& x, const Eigen::VectorXd& r0, const VecX& lo,
                                    const VecX& hi, double rel_step, bool central) {
  Eigen::MatrixXd J(r0.size(), x.size());
  Eigen::VectorXd rp, rm;
  for (Eigen::Index k = 0; k < x.size(); ++k) {
    const double step = rel_step * (hi(k) - lo(k));
    VecX xp = x, xm = x;
    xp(k) += step;
    xm(k) -= step;
    f(xp, rp);
    if (central) {
      f(xm, rm);
      J.col(k) = (rp - rm) / (2 * step);
    } else {
      J.col(k) = (rp - r0) / step;
    }
  }
  return J;
}

Linearisation output_error_linearisation(OutputErrorProblem& pb, const ParamLayout& layout, const PidParams& best,
                                         const VecX& lo, const VecX& hi, Plant plant, double& cost) {
  Linearisation lin;
  cost = pb.cost(best, plant, kAllModes, layout.modes);
  lin.r = Eigen::Map<const Eigen::VectorXd>(pb.r.data(), Eigen::Index(pb.r.size()));
  lin.series = pb.ne - pb.nb;
  Residuals f = [&](const VecX& xv, VecX& r) {
    pb.cost(layout.unpack(xv, best), plant, kAllModes, layout.modes);
    r = Eigen::Map<const Eigen::VectorXd>(pb.r.data(), Eigen::Index(pb.r.size()));
  };
  const bool central = plant == Plant::kLinear;
  lin.J = difference_jacobian(f, layout.pack(best), lin.r, lo, hi, central ? 1e-4 : 1e-5, central);
  return lin;
}

Linearisation whitened_linearisation(OutputErrorProblem& pb, const ParamLayout& layout, const PidParams& best,
                                     const VecX& lo, const VecX& hi, int ar_order[3], double& whitened_cost) {
  Linearisation lin;
  pb.simulate(best, Plant::kLinear, kAllModes);
  // the noise model of the final point's own residual, so the innovations have unit variance
  lin.noise = noise_model(pb.run, pb.data, layout.modes, pb.nb, pb.ne);
  lin.noise.band = pb.pe_band;
  const NoiseModel& noise = lin.noise;
  for (int i = 0; i < 3; ++i) ar_order[i] = int(noise.a[i].size());
  whitened_residuals(pb.run, pb.data, layout.modes, pb.nb, pb.ne, noise, lin.r);
  whitened_cost = lin.r.squaredNorm();
  lin.series = pb.ne - pb.nb - kMaxAr;
  Residuals f = [&](const VecX& xv, VecX& r) {
    pb.simulate(layout.unpack(xv, best), Plant::kLinear, kAllModes);
    whitened_residuals(pb.run, pb.data, layout.modes, pb.nb, pb.ne, noise, r);
  };
  lin.J = difference_jacobian(f, layout.pack(best), lin.r, lo, hi, 1e-4, true);
  return lin;
}

double student_t_975(int dof) {
  static constexpr double kTable[10] = {12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228};
  if (dof < 1) return std::numeric_limits<double>::infinity();
  if (dof <= 10) return kTable[dof - 1];
  const double z = 1.959964, v = double(dof), z3 = z * z * z, z5 = z3 * z * z;
  return z + (z3 + z) / (4 * v) + (5 * z5 + 16 * z3 + 3 * z) / (96 * v * v);
}

Eigen::MatrixXd jackknife_covariance(OutputErrorProblem& pb, const ParamLayout& layout, const PidParams& best,
                                     const NoiseModel& noise, const VecX& lo, const VecX& hi,
                                     const OptimOptions& optim, int blocks) {
  const Eigen::Index p = layout.size();
  Eigen::MatrixXd cov = Eigen::MatrixXd::Zero(p, p);
  const int series = pb.ne - pb.nb - kMaxAr;
  if (blocks < 2 || series < 10 * blocks) return cov;
  int modes = 0;
  for (int i = 0; i < 3; ++i) modes += (layout.modes & mode_bit(i)) ? 1 : 0;
  OptimOptions o = optim;
  o.starts = 1;
  o.local_evals = 20 * (int(p) + 1);
  o.stopval = -1;
  std::vector<VecX> est;
  for (int k = 0; k < blocks; ++k) {
    const int b0 = k * series / blocks, b1 = (k + 1) * series / blocks;
    Residuals f = [&](const VecX& xv, VecX& r) {
      pb.simulate(layout.unpack(xv, best), Plant::kLinear, kAllModes);
      whitened_residuals(pb.run, pb.data, layout.modes, pb.nb, pb.ne, noise, r);
      for (int m = 0; m < modes; ++m) r.segment(Eigen::Index(m) * series + b0, b1 - b0).setZero();
    };
    est.push_back(minimize_least_squares(f, layout.pack(best), lo, hi, o).x);
  }
  return jackknife_spread(est, p);
}

Eigen::MatrixXd jackknife_spread(const std::vector<VecX>& estimates, Eigen::Index p) {
  Eigen::MatrixXd cov = Eigen::MatrixXd::Zero(p, p);
  if (estimates.size() < 2) return cov;
  const double k = double(estimates.size());
  VecX mean = VecX::Zero(p);
  for (const VecX& e : estimates) mean += e;
  mean /= k;
  for (const VecX& e : estimates) cov += (e - mean) * (e - mean).transpose();
  return cov * ((k - 1) / k);
}

std::vector<bool> widen_to_jackknife(Eigen::MatrixXd& cov, const Eigen::MatrixXd& cj, int blocks) {
  const double t = student_t_975(blocks - 1) / 1.96;
  std::vector<bool> widened(std::size_t(cov.rows()), false);
  for (Eigen::Index k = 0; k < cov.rows(); ++k) {
    const double vj = cj(k, k) * t * t;
    if (vj > cov(k, k) && std::isfinite(vj)) {
      const double scale = std::sqrt(vj / std::max(cov(k, k), 1e-300));
      cov.row(k) *= scale;
      cov.col(k) *= scale;
      widened[std::size_t(k)] = true;
    }
  }
  return widened;
}

double information_rcond(const Eigen::MatrixXd& J) {
  const Eigen::Index p = J.cols();
  Eigen::MatrixXd Js = J;
  double cmax = 0;
  for (Eigen::Index k = 0; k < p; ++k) cmax = std::max(cmax, J.col(k).norm());
  bool dead = false;
  for (Eigen::Index k = 0; k < p; ++k) {
    const double c = J.col(k).norm();
    if (!(c > 1e-12 * cmax) || !std::isfinite(c)) dead = true;
    else Js.col(k) /= c;
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(Js.transpose() * Js);
  const double emax = es.eigenvalues().maxCoeff(), emin = es.eigenvalues().minCoeff();
  return dead || !(emax > 0) ? 0.0 : std::max(0.0, emin / emax);
}

Eigen::MatrixXd correlation(const Eigen::MatrixXd& cov) {
  const Eigen::VectorXd se = cov.diagonal().cwiseMax(0.0).cwiseSqrt();
  Eigen::MatrixXd rho = cov;
  for (Eigen::Index a = 0; a < cov.rows(); ++a)
    for (Eigen::Index b = 0; b < cov.cols(); ++b)
      rho(a, b) = se(a) > 0 && se(b) > 0 ? cov(a, b) / (se(a) * se(b)) : (a == b ? 1.0 : 0.0);
  return rho;
}

double bic(const Vec3& innovation_var, unsigned modes, int T, int k) {
  double b = 0;
  int M = 0;
  for (int i = 0; i < 3; ++i) {
    if (!(modes & mode_bit(i))) continue;
    b += double(T) * std::log(std::max(innovation_var(i), 1e-300));
    ++M;
  }
  return b + double(k) * std::log(double(M) * double(T));
}

void residual_diagnostics(OutputErrorProblem& pb, const ParamLayout& layout, const PidParams& best, Plant plant,
                          TimeDomainResult& out) {
  const int T = pb.ne - pb.nb - kMaxAr;
  if (T <= 4 * kMaxAr) return;
  pb.simulate(best, plant, kAllModes);
  const NoiseModel nm = noise_model(pb.run, pb.data, layout.modes, pb.nb, pb.ne);
  Eigen::VectorXd wr;
  whitened_residuals(pb.run, pb.data, layout.modes, pb.nb, pb.ne, nm, wr);
  out.residual_samples = T;
  int j = 0;
  for (int i = 0; i < 3; ++i) {
    if (!(layout.modes & mode_bit(i))) continue;
    out.whiteness[i] = ljung_box(wr.segment(Eigen::Index(j) * T, T));
    out.innovation_var(i) = nm.sigma[i] * nm.sigma[i];
    ++j;
  }
  out.bic = bic(out.innovation_var, layout.modes, T, layout.size());
}

}  // namespace rovlab::ident::stages
