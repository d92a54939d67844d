// What the validation programs (person_validation, mc_validation) share: the admin API call and
// the number formats of their tables.
#pragma once

#include <chrono>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

#include "../server/test_client.hpp"

namespace rovlab::synth {

// METHOD TARGET with the admin key; the body as JSON, or an exception naming the status
inline nlohmann::json admin_call(unsigned short port, const std::string& key, const std::string& method,
                                 const std::string& target) {
  const auto r = test::http(port, method, target, {}, {{"Authorization", "Bearer " + key}}, std::chrono::seconds(60));
  if (r.status != 200) throw std::runtime_error(method + " " + target + ": " + std::to_string(r.status) + " " + r.body);
  return r.body_json();
}

// v with prec decimals, "-" when not finite
inline std::string fmt(double v, int prec = 3) {
  if (!std::isfinite(v)) return "-";
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", prec, v);
  return b;
}

// a relative error as a signed percentage with `decimals` decimals, "-" when not finite
inline std::string pct(double v, int decimals = 0) {
  if (!std::isfinite(v)) return "-";
  char b[64];
  std::snprintf(b, sizeof b, "%+.*f%%", decimals, 100 * v);
  return b;
}

}  // namespace rovlab::synth
