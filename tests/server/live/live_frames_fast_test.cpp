// The frames' numbers (detail::append_fixed) against their reference, std::to_chars in fixed
// format with the same trimming (detail::append_fixed_to_chars): the same text for every value,
// exact decimal ties and values a hair either side of them, every magnitude, both signs, zeros,
// NaN and the infinities. A frame's text is these numbers and fixed punctuation, so a frame
// equals what the reference would have written (live_test.cpp reads frames back as JSON).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <string>

#include "rovlab/live/live.hpp"

namespace rovlab::live {
namespace {

void expect_same(double v, int precision) {
  std::string fast, ref;
  detail::append_fixed(fast, v, precision);
  detail::append_fixed_to_chars(ref, v, precision);
  ASSERT_EQ(fast, ref) << "v = " << std::hexfloat << v << std::defaultfloat << " (" << v << "), precision "
                       << precision;
}

TEST(LiveFramesFast, SpecialValues) {
  const double inf = std::numeric_limits<double>::infinity();
  for (int p = 1; p <= 9; ++p)
    for (double v : {0.0, -0.0, 1.0, -1.0, 0.5, -0.5, 1e-300, -1e-300, 4.9e-324, inf, -inf,
                     std::numeric_limits<double>::quiet_NaN(), 1e15, -1e15, 999999999999999.9, 1e15 - 0.125,
                     9.2e18, 1.8e19, 1e300, -1e300, std::numeric_limits<double>::max(), 0.99999, 0.999949999,
                     0.99995, -0.99995, 0.00005, -0.00005, 0.00015, 0.125, 0.375, -2.5, 1.7665488001235e12,
                     1766548800123.4565, 359.9995, -179.9995, 180.0})
      expect_same(v, p);
}

TEST(LiveFramesFast, TiesAndTheirNeighbours) {
  // k / 2^n: exact binary values, many of them exact decimal ties at some precision
  for (int p = 1; p <= 6; ++p)
    for (int n = 1; n <= 24; ++n)
      for (int k = -300; k <= 300; ++k) {
        const double v = std::ldexp(double(k), -n) + (k % 7) * 3.0;
        expect_same(v, p);
        expect_same(std::nextafter(v, 1e300), p);
        expect_same(std::nextafter(v, -1e300), p);
      }
  // decimal halves at the frames' precisions, as written and one or two ulps either side
  for (int p = 1; p <= 4; ++p) {
    const double step = std::pow(10.0, -p);
    for (int i = -20000; i <= 20000; ++i) {
      double v = (double(i) + 0.5) * step;
      for (int u = 0; u < 3; ++u) {
        expect_same(v, p);
        v = std::nextafter(v, 1e300);
      }
      v = (double(i) + 0.5) * step;
      for (int u = 0; u < 3; ++u) {
        v = std::nextafter(v, -1e300);
        expect_same(v, p);
      }
    }
  }
}

TEST(LiveFramesFast, RandomValuesOfEveryMagnitude) {
  std::mt19937_64 rng(24);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i < 400000; ++i) {
    const int e = int(rng() % 70) - 30;  // 1e-30 .. 1e40
    const double v = u(rng) * std::pow(10.0, e);
    expect_same(v, 1 + int(rng() % 4));
  }
  // what frames carry: poses, angles, ranges, Unix ms, delays
  for (int i = 0; i < 200000; ++i) {
    expect_same(200.0 * u(rng), 4);
    expect_same(180.0 * u(rng), 3);
    expect_same(1.7665488e12 + 1e9 * u(rng), 3);
    expect_same(500.0 + 100.0 * u(rng), 1);
    expect_same(400.0 * std::fabs(u(rng)), 2);
  }
}

}  // namespace
}  // namespace rovlab::live
