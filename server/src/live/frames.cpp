// Frames at display rate from the plant sub-steps, and the messages a session sends. Frames are
// the hot path of the server (30 per second per session): written by hand, not through a DOM.
#include <algorithm>
#include <charconv>
#include <cmath>

#include "rovlab/core/kinematics.hpp"
#include "rovlab/live/live.hpp"

namespace rovlab::live {

namespace {

// the dofs that are angles in eta: interpolated the short way round
bool is_angle(int i) { return i >= kRoll; }

void num(std::string& out, double v, int precision) { detail::append_fixed(out, v, precision); }

// "k": in an object being written, after a comma where a field came before it
void key(std::string& out, const char* k) {
  if (out.back() != '{') out += ',';
  out += '"';
  out += k;
  out += "\":";
}

// "k":v, v a number with that many decimals (trailing zeros trimmed)
void field(std::string& out, const char* k, double v, int precision) {
  key(out, k);
  num(out, v, precision);
}

double deg(double rad) { return wrap_angle(rad) / kDeg; }

// the target a frame shows at its t: a multisine's own value (the path between the ticks' samples
// is their chord, which the person would see as a low-passed target: -4.6 % at 1.2 Hz), else the
// path's
PathPoint target_at(const Scenario& s, double t) {
  return s.multisine ? multisine_target(*s.multisine, t) : s.path->at(t);
}

}  // namespace

namespace detail {

// "v" with that many decimals, rounded as std::to_chars rounds (correctly, ties to even), then
// trailing zeros of the fraction trimmed and "-0" written "0"; NaN and infinities as null.
// The reference: std::to_chars in fixed format (Ryu's printf, ~10 times the cost of the rest of a
// number; a frame has ~100 of them).
void append_fixed_to_chars(std::string& out, double v, int precision) {
  if (!std::isfinite(v)) {  // never emit NaN: it is not JSON
    out += "null";
    return;
  }
  char buf[400];
  auto r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed, precision);
  // trim trailing zeros of the fraction ("1.2500" -> "1.25", "3.000" -> "3")
  char* end = r.ptr;
  if (precision > 0) {
    while (end[-1] == '0') --end;
    if (end[-1] == '.') --end;
  }
  if (end - buf == 2 && buf[0] == '-' && buf[1] == '0') {  // "-0"
    out += '0';
    return;
  }
  out.append(buf, end);
}

// The same, fast: |v| = I + F with I = floor(|v|) and F = |v| - I both exact, then F 10^p
// rounded to an integer. The product's rounding error is at most 10^p 2^-53 (1.1e-10 at p = 6;
// the frames use 1 to 4), so the rounding goes the same way as on the exact value unless F 10^p
// lies within 1e-9 of a half: those (and |v| >= 1e15, and precisions past 6, where the error
// could pass the guard) take to_chars.
void append_fixed(std::string& out, double v, int precision) {
  static constexpr double kPow10[] = {1, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6};
  const double a = std::fabs(v);
  if (!(a < 1e15) || precision < 1 || precision > 6) return append_fixed_to_chars(out, v, precision);
  const double whole = std::floor(a);
  const double scaled = (a - whole) * kPow10[precision];
  double units = std::floor(scaled);
  const double rest = scaled - units;
  if (std::fabs(rest - 0.5) < 1e-9) return append_fixed_to_chars(out, v, precision);
  if (rest > 0.5) units += 1;
  auto int_part = std::uint64_t(whole);
  auto frac = std::uint64_t(units);
  const auto one = std::uint64_t(kPow10[precision]);
  if (frac >= one) {  // 0.99996 -> 1
    frac -= one;
    ++int_part;
  }
  if (int_part == 0 && frac == 0) {  // "0", "-0" and "-0.0000" alike
    out += '0';
    return;
  }
  char buf[48];
  char* p = buf;
  if (std::signbit(v)) *p++ = '-';
  p = std::to_chars(p, buf + sizeof buf, int_part).ptr;
  if (frac != 0) {
    int digits = precision;
    while (frac % 10 == 0) {  // trailing zeros trimmed
      frac /= 10;
      --digits;
    }
    *p++ = '.';
    char* const f = p;
    p += digits;
    for (char* q = p; q > f;) {
      *--q = char('0' + frac % 10);
      frac /= 10;
    }
  }
  out.append(buf, p);
}

}  // namespace detail

FrameSampler::FrameSampler(double rate, const Vec6& eta0) : rate_(rate) {
  prev_.t = 0;
  prev_.eta = eta0;
}

void FrameSampler::add(const SubState& s, std::vector<FramePose>& out) {
  constexpr double kEps = 1e-9;
  // frame 0 is the initial state
  if (next_k_ == 0 && prev_.t <= kEps) {
    out.push_back({0, 0.0, prev_.eta});
    next_k_ = 1;
  }
  if (s.t <= prev_.t + kEps) return;  // a repeated state (the start of an interval)
  for (;;) {
    const double t_k = double(next_k_) / rate_;
    if (t_k > s.t + kEps) break;
    const double a = std::clamp((t_k - prev_.t) / (s.t - prev_.t), 0.0, 1.0);
    FramePose f;
    f.k = next_k_;
    f.t = t_k;
    for (int i = 0; i < 6; ++i) {
      const double d = is_angle(i) ? wrap_angle(s.eta[i] - prev_.eta[i]) : s.eta[i] - prev_.eta[i];
      f.eta[i] = prev_.eta[i] + a * d;
    }
    out.push_back(f);
    ++next_k_;
  }
  prev_ = s;
}

nlohmann::json scenario_view(const Scenario& s, double frame_rate) {
  nlohmann::json marks = nlohmann::json::array();
  for (const Mark& m : s.marks) marks.push_back({{"x", m.x}, {"y", m.y}});
  nlohmann::json path = nlohmann::json::array();
  double depth = s.eta0 ? (*s.eta0)[kZ] : 0.0;
  if (s.path && !s.path->samples().empty()) {
    depth = s.path->depth();
    // decimated to at most ~1000 points
    const auto& pts = s.path->samples();
    const std::size_t step = std::max<std::size_t>(1, (pts.size() + 999) / 1000);
    // [x, y, psi_deg]: the intended heading too (wrapped to (-180, 180]); [x, y] pairs still read
    auto point = [](const PathPoint& p) { return nlohmann::json::array({p.pose[0], p.pose[1], deg(p.pose[2])}); };
    for (std::size_t i = 0; i < pts.size(); i += step) path.push_back(point(pts[i]));
    if ((pts.size() - 1) % step != 0) path.push_back(point(pts.back()));
  }
  const char* mission = s.mission == MissionKind::kMarks       ? "marks"
                        : s.mission == MissionKind::kRandom    ? "random"
                        : s.mission == MissionKind::kMultisine ? "multisine"
                                                               : "open_loop";
  return {{"name", s.name},
          {"camera", s.camera == Camera::kInboard ? "inboard" : "external"},
          {"mission", mission},
          {"duration", s.duration},
          {"h", s.controller.h},
          {"video_delay", s.video_delay},
          {"frame_rate", frame_rate},
          {"depth", depth},
          {"marks", std::move(marks)},
          {"reach_radius", s.reach_radius},
          {"path", std::move(path)}};
}

std::string frame_message(const Scenario& s, const FramePose& f, const FrameExtras& x) {
  std::string out;
  out.reserve(360 + 120 * (s.marks.size() + 1));
  out += "{\"type\":\"frame\"";
  key(out, "k");
  out += std::to_string(f.k);
  field(out, "t_sim", f.t, 4);
  field(out, "t_server", x.t_server, 3);
  out += ",\"pose\":{";
  field(out, "x", f.eta[kX], 4);
  field(out, "y", f.eta[kY], 4);
  field(out, "z", f.eta[kZ], 4);
  field(out, "phi_deg", deg(f.eta[kRoll]), 3);
  field(out, "theta_deg", deg(f.eta[kPitch]), 3);
  field(out, "psi_deg", deg(f.eta[kYaw]), 3);
  out += "},\"marks\":[";

  // the marks in the body frame of the seen pose: rel = R_nb^T (p_mark - p)
  const Mat3 R_nb = rotation_zyx(f.eta[kRoll], f.eta[kPitch], f.eta[kYaw]);
  const double depth = s.path ? s.path->depth() : f.eta[kZ];
  auto mark = [&](int i, double mx, double my, bool reached) {
    const Vec3 d_ned(mx - f.eta[kX], my - f.eta[kY], depth - f.eta[kZ]);
    const Vec3 rel = R_nb.transpose() * d_ned;
    if (i > 0) out += ',';
    out += '{';
    key(out, "i");
    out += std::to_string(i);
    field(out, "x", mx, 4);
    field(out, "y", my, 4);
    key(out, "reached");
    out += reached ? "true" : "false";
    field(out, "rel_x", rel[0], 4);
    field(out, "rel_y", rel[1], 4);
    field(out, "rel_z", rel[2], 4);
    field(out, "bearing_deg", std::atan2(rel[1], rel[0]) / kDeg, 3);
    field(out, "range", rel.norm(), 4);
    out += '}';
  };
  // the target at the frame's instant, once: a multisine's is a sum of sines per mode
  const PathPoint target = s.path ? target_at(s, f.t) : PathPoint{};
  int marks_total = 0;
  if (s.mission == MissionKind::kMarks) {
    marks_total = int(s.marks.size());
    for (int i = 0; i < marks_total; ++i)
      mark(i, s.marks[std::size_t(i)].x, s.marks[std::size_t(i)].y, i < x.marks_reached);
  } else if ((s.mission == MissionKind::kRandom || s.mission == MissionKind::kMultisine) && s.path) {
    // a random or multisine mission has one moving target: the intended pose eta_h,r(t)
    mark(0, target.pose[0], target.pose[1], false);
  }
  // the reference the identification assumes the person tracks: eta_h,r(t_sim) and its rate
  // (NED); on a path of marks the pacer moving at the cruise speed, on a random or multisine path
  // the target
  out += "],\"target\":";
  if (s.path) {
    const PathPoint& p = target;
    out += '{';
    field(out, "x", p.pose[0], 4);
    field(out, "y", p.pose[1], 4);
    field(out, "psi_deg", deg(p.pose[2]), 3);
    field(out, "vx", p.rate[0], 4);
    field(out, "vy", p.rate[1], 4);
    field(out, "r_dps", p.rate[2] / kDeg, 3);
    out += '}';
  } else {
    out += "null";  // open loop: nothing to track
  }
  out += ",\"hud\":{";
  field(out, "t", f.t, 2);
  key(out, "marks_reached");
  out += std::to_string(s.mission == MissionKind::kMarks ? x.marks_reached : 0);
  key(out, "marks_total");
  out += std::to_string(marks_total);
  key(out, "camera");
  out += s.camera == Camera::kInboard ? "\"inboard\"" : "\"external\"";
  key(out, "delay_ms");
  if (x.delay_ms)
    num(out, *x.delay_ms, 1);
  else
    out += "null";
  key(out, "saturated");
  out += x.saturated ? "true" : "false";
  out += "}}";
  return out;
}

std::string error_message(std::string_view code, std::string_view message, std::string_view field) {
  nlohmann::json j = {{"type", "error"}, {"code", code}, {"message", message}};
  if (!field.empty()) j["field"] = field;
  return j.dump();
}

}  // namespace rovlab::live
