// Frequency-domain identification over the human band; see frequency_domain.hpp.
#include "rovlab/core/ident/frequency_domain.hpp"

#include <Eigen/Dense>
#include <unsupported/Eigen/FFT>

#include <algorithm>
#include <cmath>
#include <sstream>

#include "time_domain_stages.hpp"

namespace rovlab::ident {
namespace {

inline double table_unit(const Vec3& pose, int i) { return i == 2 ? pose(2) / kDeg : pose(i); }

// FFT of a mode's series over [nb, ne) minus the recorded window's end-point line, scaled by h
struct Transformer {
  Eigen::FFT<double> fft;
  std::vector<double> in;
  std::vector<std::complex<double>> out;

  void spectrum(const PreparedRun& run, const std::vector<Vec3>* model, int i, int nb, int ne, int bins,
                std::vector<std::complex<double>>& dst) {
    const int T = ne - nb;
    const double y0 = table_unit(run.pose(nb), i), y1 = table_unit(run.pose(ne - 1), i);
    in.resize(std::size_t(T));
    for (int n = 0; n < T; ++n) {
      const Vec3& p = model ? (*model)[std::size_t(nb + n)] : run.pose(nb + n);
      const double line = y0 + (y1 - y0) * double(n) / double(std::max(1, T - 1));
      in[std::size_t(n)] = table_unit(p, i) - line;
    }
    fft.fwd(out, in);
    dst.resize(std::size_t(bins));
    for (int k = 0; k < bins; ++k) dst[std::size_t(k)] = out[std::size_t(k + 1)] * run.h;
  }
};

struct Grid {
  int bins = 0, band_bins = 0;
  double df = 0;
};

Grid grid_of(const PreparedRun& run, int nb, int ne, double band_hz, double plot_hz) {
  using K = IdentError::Kind;
  const int T = ne - nb;
  Grid g;
  g.df = 1.0 / (double(T) * run.h);
  const double nyquist = 0.5 / run.h;
  std::ostringstream o;
  if (!std::isfinite(band_hz) || band_hz <= 0 || band_hz > nyquist) {
    o << "frequency band " << band_hz << " Hz lies outside the data: it must be positive and at most the Nyquist "
      << "frequency " << nyquist << " Hz of the " << run.h << " s sampling";
    throw IdentError(K::kBand, o.str());
  }
  // bins k = 1 .. with f_k = k df < band
  g.band_bins = int(std::ceil(band_hz / g.df)) - 1;
  if (g.band_bins < 3) {
    o << "frequency band " << band_hz << " Hz holds " << std::max(0, g.band_bins) << " bins of the " << T * run.h
      << " s window (resolution " << g.df << " Hz); at least 3 are needed: a longer window or a wider band";
    throw IdentError(K::kBand, o.str());
  }
  g.bins = std::max(g.band_bins, std::min(T / 2 - 1, int(std::floor(std::min(plot_hz, nyquist) / g.df))));
  return g;
}

}  // namespace

Spectra window_spectra(const PreparedRun& run, const LoopData& model, int nb, int ne, double band_hz,
                       double plot_hz) {
  const Grid g = grid_of(run, nb, ne, band_hz, plot_hz);
  Spectra s;
  s.band_bins = g.band_bins;
  for (int k = 1; k <= g.bins; ++k) s.f_hz.push_back(g.df * k);
  Transformer tr;
  for (int i = 0; i < 3; ++i) {
    tr.spectrum(run, nullptr, i, nb, ne, g.bins, s.mode[i].recorded);
    tr.spectrum(run, &model.pose, i, nb, ne, g.bins, s.mode[i].model);
  }
  return s;
}

FrequencyResult identify_frequency_domain(const PreparedRun& run, const FrequencyOptions& o) {
  using K = IdentError::Kind;
  if ((o.modes & kAllModes) == 0) throw IdentError(K::kBadOption, "no mode to identify");
  int nb = 0, ne = 0;
  window_ticks(run, o.window_start, o.window_end, nb, ne);
  const Grid g = grid_of(run, nb, ne, o.band_hz, o.plot_hz);
  const int B = g.band_bins;

  // the recorded spectra over the band, and the weights 1 / sum |Y|^2
  Transformer tr;
  std::vector<std::complex<double>> rec[3], mod;
  Vec3 w = Vec3::Zero();
  for (int i = 0; i < 3; ++i) {
    if (!(o.modes & mode_bit(i))) continue;
    tr.spectrum(run, nullptr, i, nb, ne, B, rec[i]);
    double e = 0;
    for (const auto& c : rec[i]) e += std::norm(c);
    w(i) = e > 0 ? 1.0 / e : 0.0;
  }

  FrequencyResult out;
  out.fit = o.fit;
  // start: the caller's, or the equation-error estimate (then also among the multi-starts)
  const PidParams seed = equation_error(run, seed_options(o)).pid;
  out.start = o.start ? *o.start : seed;

  LinearLoop loop(run, o.filter);
  LoopData d;
  ParamLayout layout;
  layout.modes = o.modes & kAllModes;
  layout.video_delay = run.setup.video_delay;
  layout.feedforward_gain = o.estimate_feedforward_gain && o.base.feedforward;
  layout.delay = o.estimate_delays;
  layout.prediction = o.estimate_delays && !o.tie_prediction;
  layout.fixed_derivative = o.fixed_derivative & layout.modes;
  out.fixed_derivative = layout.fixed_derivative;
  VecX lo, hi;
  layout.bounds(o.bounds, lo, hi);

  // the residuals of both fits at a parameter vector: per mode and band bin, sqrt(w) times the
  // real and imaginary parts of Y - Y^ (complex fit) or |Y| - |Y^| (magnitude fit)
  auto residuals = [&](const VecX& x, VecX& rc, VecX& rm) {
    loop.simulate(layout.unpack(x, out.start), d, kAllModes, ne);
    ++out.evaluations;
    int modes = 0;
    for (int i = 0; i < 3; ++i) modes += (o.modes & mode_bit(i)) ? 1 : 0;
    rc.resize(2 * B * modes);
    rm.resize(B * modes);
    int j = 0;
    for (int i = 0; i < 3; ++i) {
      if (!(o.modes & mode_bit(i))) continue;
      tr.spectrum(run, &d.pose, i, nb, ne, B, mod);
      const double sw = std::sqrt(w(i));
      for (int k = 0; k < B; ++k) {
        const std::complex<double> e = rec[i][std::size_t(k)] - mod[std::size_t(k)];
        rc(2 * (j * B + k)) = sw * e.real();
        rc(2 * (j * B + k) + 1) = sw * e.imag();
        rm(j * B + k) = sw * (std::abs(rec[i][std::size_t(k)]) - std::abs(mod[std::size_t(k)]));
      }
      ++j;
    }
  };
  VecX rc_buf, rm_buf;
  VecX bin_weight;  // the noise weighting of the complex fit's residuals (empty: none)
  Residuals f = [&](const VecX& x, VecX& r) {
    residuals(x, rc_buf, rm_buf);
    r = o.fit == SpectrumFit::kComplex ? rc_buf : rm_buf;
    if (bin_weight.size() == r.size()) r = r.cwiseProduct(bin_weight);
  };
  const int per_bin = o.fit == SpectrumFit::kComplex ? 2 : 1;
  // each residual's local power: its bin's residual power averaged over +/-3 neighbouring bins of
  // its mode (the bins of a stationary residual are nearly independent with a variance that
  // follows its spectrum)
  auto local_power = [&](const VecX& r0) {
    const int M = int(r0.size()) / (per_bin * B);
    VecX s2(r0.size());
    for (int m = 0; m < M; ++m)
      for (int k = 0; k < B; ++k) {
        double acc = 0;
        int cnt = 0;
        for (int q = std::max(0, k - 3); q <= std::min(B - 1, k + 3); ++q)
          for (int c = 0; c < per_bin; ++c) {
            const double v = r0(per_bin * (m * B + q) + c);
            acc += v * v, ++cnt;
          }
        for (int c = 0; c < per_bin; ++c) s2(per_bin * (m * B + k) + c) = acc / cnt;
      }
    return s2;
  };
  const VecX x0 = layout.pack(out.start).cwiseMax(lo).cwiseMin(hi);
  // Levenberg-Marquardt on the spectrum residuals: a handful of iterations where a
  // derivative-free search spent its whole budget
  OptimResult res =
      minimize_least_squares(f, x0, lo, hi, o.optim, {layout.pack(seed).cwiseMax(lo).cwiseMin(hi)});
  // the noise-weighted complex fit (FrequencyOptions::noise_weighted): each residual divided by
  // the square root of its local power at the output-error optimum, the weights re-estimated once
  // (the frequency domain's prediction-error estimate: the remnant's closed-loop response at
  // the band's low end no longer outweighs the bins where the delay and the lead show)
  const double oe_cost = res.cost;
  bool weighted = false;
  if (o.fit == SpectrumFit::kComplex && o.noise_weighted && res.cost > kPerfectSpectrumFit) {
    OptimOptions wo = o.optim;
    wo.starts = 1;
    wo.stopval = -1;
    for (int pass = 0; pass < 2; ++pass) {
      bin_weight.resize(0);
      residuals(res.x, rc_buf, rm_buf);
      const VecX s2 = local_power(rc_buf);
      const double floor = 1e-6 * s2.maxCoeff();
      bin_weight = s2.cwiseMax(floor).cwiseSqrt().cwiseInverse();
      const OptimResult rw = minimize_least_squares(f, res.x, lo, hi, wo);
      res.x = rw.x, res.cost = rw.cost, res.converged = res.converged && rw.converged;
      res.evaluations += rw.evaluations;
      if (!rw.converged) res.message = "noise-weighted stage: " + rw.message;
    }
    weighted = true;
  }
  out.noise_weighted = weighted;
  out.pid = layout.unpack(res.x, out.start);
  out.converged = res.converged;
  out.status = res.message;
  out.minima = res.minima;
  out.chosen = res.chosen;
  residuals(res.x, rc_buf, rm_buf);
  out.complex_cost = rc_buf.squaredNorm();
  out.magnitude_cost = rm_buf.squaredNorm();
  out.cost = o.fit == SpectrumFit::kComplex ? out.complex_cost : out.magnitude_cost;

  // intervals: the residual Jacobian at the optimum (central differences) and the spectral
  // noise estimate, each bin's residual power smoothed over +/-3 bins of its mode
  {
    const VecX raw = o.fit == SpectrumFit::kComplex ? rc_buf : rm_buf;
    const int p = layout.size();
    {
      const double N = double(raw.size());
      if (weighted) {
        // -2 log L of Gaussian residuals with each one's local power: comparable between the
        // PID and the reduced PID, each at its own optimum and noise estimate
        const VecX s2 = local_power(raw).cwiseMax(1e-300);
        out.bic = s2.array().log().sum() + raw.cwiseAbs2().cwiseQuotient(s2).sum() + double(p) * std::log(N);
      } else {
        out.bic = N * std::log(std::max(raw.squaredNorm(), 1e-300) / N) + double(p) * std::log(N);
      }
    }
    VecX r0;
    f(res.x, r0);
    Eigen::MatrixXd J(r0.size(), p);
    VecX rp, rm;
    for (int k = 0; k < p; ++k) {
      const double step = 1e-5 * (hi(k) - lo(k));
      VecX xp = res.x, xm = res.x;
      xp(k) = std::min(hi(k), xp(k) + step);
      xm(k) = std::max(lo(k), xm(k) - step);
      f(xp, rp);
      f(xm, rm);
      J.col(k) = (rp - rm) / std::max(xp(k) - xm(k), 1e-300);
    }
    const VecX s2 = local_power(r0);
    const double dof = double(r0.size()) / double(std::max<Eigen::Index>(1, r0.size() - p));
    const Eigen::MatrixXd A = J.transpose() * J;
    const Eigen::MatrixXd Ainv = A.completeOrthogonalDecomposition().pseudoInverse();
    const Eigen::MatrixXd S = J.transpose() * s2.asDiagonal() * J;
    Eigen::MatrixXd cov = dof * Ainv * S * Ainv;
    // a person's run (FrequencyOptions::jackknife_blocks): the delete-a-group jackknife over the
    // band's bins in `blocks` interleaved groups (bin k in group k mod blocks, so every group
    // spans the band), each refit from the optimum under its weights with that group left out of
    // every mode; its standard error (Student's t) replaces the sandwich's where it is the wider,
    // the correlations kept. (Contiguous blocks of bins were measured first: leaving out the
    // band's low end, where K_P and g are read, gave K_P intervals of +/-50-380 %.)
    std::vector<bool> from_jackknife(std::size_t(p), false);
    const int blocks = o.jackknife_blocks;
    if (weighted && blocks >= 2 && B >= 2 * blocks) {
      const VecX w_opt = bin_weight;
      OptimOptions jo = o.optim;
      jo.starts = 1;
      jo.local_evals = 20 * (p + 1);
      jo.stopval = -1;
      const int M = int(r0.size()) / (per_bin * B);
      std::vector<VecX> est;
      for (int b = 0; b < blocks; ++b) {
        bin_weight = w_opt;
        for (int m = 0; m < M; ++m)
          for (int k = b; k < B; k += blocks) bin_weight.segment(per_bin * (m * B + k), per_bin).setZero();
        est.push_back(minimize_least_squares(f, res.x, lo, hi, jo).x);
      }
      bin_weight = w_opt;
      from_jackknife = stages::widen_to_jackknife(cov, stages::jackknife_spread(est, p), blocks);
    }
    out.params = param_estimates(layout, res.x, cov, lo, hi, layout.pack(seed), o.window_end - o.window_start,
                                 out.warnings);
    for (std::size_t k = 0; k < out.params.size(); ++k) out.params[k].jackknife = from_jackknife[k];
    const VecX diag = A.diagonal();
    bool dead = false;
    for (int k = 0; k < p; ++k) dead = dead || !(diag(k) > 1e-24 * diag.maxCoeff());
    Eigen::MatrixXd As = A;
    if (!dead)
      As = diag.cwiseSqrt().cwiseInverse().asDiagonal() * A * diag.cwiseSqrt().cwiseInverse().asDiagonal();
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(As);
    out.info_rcond = dead || !(es.eigenvalues().maxCoeff() > 0)
                         ? 0.0
                         : std::max(0.0, es.eigenvalues().minCoeff() / es.eigenvalues().maxCoeff());
  }

  // which minimum: did the search from the start alone end in a worse one?
  if (out.minima.size() > 1) {
    const double c0 = out.minima.front().cost;
    out.start_basin_worse = c0 > 1.5 * oe_cost + 1e-12;
    if (out.start_basin_worse) {
      std::ostringstream m;
      m << "the search from the start point ended in a worse local minimum (cost " << c0 << " against " << oe_cost
        << "); the multi-start took minimum " << out.chosen << " of " << out.minima.size();
      out.warnings.push_back(m.str());
    }
  }
  // a magnitude optimum whose phases do not fit: the complex misfit dwarfs the magnitude misfit
  if (o.fit == SpectrumFit::kMagnitude) {
    out.phase_mismatch = out.complex_cost > 4.0 * out.magnitude_cost + 0.05;
    if (out.phase_mismatch) {
      std::ostringstream m;
      m << "the magnitude fit matches the amplitudes but not the phases (complex misfit " << out.complex_cost
        << " against magnitude misfit " << out.magnitude_cost << "): a wrong minimum, or a delay the model lacks";
      out.warnings.push_back(m.str());
    }
  }
  if (!out.converged)
    out.warnings.push_back("the optimisation did not converge (" + out.status +
                           "): the parameters are its best point, not a converged estimate");

  loop.simulate(out.pid, d);
  out.spectra = window_spectra(run, d, nb, ne, o.band_hz, o.plot_hz);
  return out;
}

}  // namespace rovlab::ident
