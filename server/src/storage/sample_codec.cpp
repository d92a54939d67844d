// The binary form of a chunk of samples: a header (magic, format version, sample count, doubles
// per sample) then, per sample, its fields as IEEE-754 doubles in a fixed order, little-endian.
// Exact: a run read back is bitwise the run that was stored.
#include <bit>
#include <cstring>

#include "rovlab/storage/storage.hpp"

namespace rovlab::storage {

namespace {

constexpr std::uint32_t kMagic = 0x52534d50;  // "PMSR"
constexpr std::uint32_t kVersion = 1;
// t, eta, nu, eta_r, nu_r, eta_hr, delta, command, tau, tau_applied, f, saturated, v_c, tau_c,
// marks_reached
constexpr std::uint32_t kPerSample = 1 + 6 + 6 + 6 + 6 + 3 + 3 + 3 + 6 + 6 +
                                     Allocation::kMaxThrusters + 1 + 3 + 6 + 1;

static_assert(std::endian::native == std::endian::little,
              "the sample codec writes the host's doubles as they are: little-endian only");

class Writer {
 public:
  explicit Writer(std::string& out) : out_(out) {}
  void u32(std::uint32_t v) { out_.append(reinterpret_cast<const char*>(&v), sizeof v); }
  void d(double v) { out_.append(reinterpret_cast<const char*>(&v), sizeof v); }
  template <int N>
  void v(const Eigen::Matrix<double, N, 1>& m) {
    for (int i = 0; i < N; ++i) d(m[i]);
  }

 private:
  std::string& out_;
};

class Reader {
 public:
  explicit Reader(const std::string& in) : in_(in) {}
  std::uint32_t u32() {
    std::uint32_t v;
    take(&v, sizeof v);
    return v;
  }
  double d() {
    double v;
    take(&v, sizeof v);
    return v;
  }
  template <int N>
  void v(Eigen::Matrix<double, N, 1>& m) {
    for (int i = 0; i < N; ++i) m[i] = d();
  }

 private:
  void take(void* p, std::size_t n) {
    if (pos_ + n > in_.size()) throw Error("sample chunk is truncated");
    std::memcpy(p, in_.data() + pos_, n);
    pos_ += n;
  }
  const std::string& in_;
  std::size_t pos_ = 0;
};

}  // namespace

std::string encode_samples(std::span<const Sample> samples) {
  std::string out;
  out.reserve(16 + samples.size() * kPerSample * sizeof(double));
  Writer w(out);
  w.u32(kMagic);
  w.u32(kVersion);
  w.u32(std::uint32_t(samples.size()));
  w.u32(kPerSample);
  for (const Sample& s : samples) {
    w.d(s.t);
    w.v(s.eta);
    w.v(s.nu);
    w.v(s.eta_r);
    w.v(s.nu_r);
    w.v(s.eta_hr);
    w.v(s.delta);
    w.v(s.command);
    w.v(s.tau);
    w.v(s.tau_applied);
    for (double f : s.f) w.d(f);
    w.d(double(s.saturated));
    w.v(s.v_c);
    w.v(s.tau_c);
    w.d(double(s.marks_reached));
  }
  return out;
}

std::vector<Sample> decode_samples(const std::string& blob) {
  Reader r(blob);
  if (r.u32() != kMagic) throw Error("sample chunk has a wrong magic number");
  if (const auto v = r.u32(); v != kVersion)
    throw Error("sample chunk format " + std::to_string(v) + " is unknown");
  const std::uint32_t n = r.u32();
  if (r.u32() != kPerSample) throw Error("sample chunk has a wrong record size");
  if (blob.size() != 16 + std::size_t(n) * kPerSample * sizeof(double))
    throw Error("sample chunk size does not match its count");
  std::vector<Sample> out(n);
  for (Sample& s : out) {
    s.t = r.d();
    r.v(s.eta);
    r.v(s.nu);
    r.v(s.eta_r);
    r.v(s.nu_r);
    r.v(s.eta_hr);
    r.v(s.delta);
    r.v(s.command);
    r.v(s.tau);
    r.v(s.tau_applied);
    for (double& f : s.f) f = r.d();
    s.saturated = unsigned(r.d());
    r.v(s.v_c);
    r.v(s.tau_c);
    s.marks_reached = int(r.d());
  }
  return out;
}

}  // namespace rovlab::storage
