// Options every job request shares (rovlab/app/job_options.hpp).
#include "rovlab/app/job_options.hpp"

#include <cmath>
#include <cstdio>

#include "rovlab/app/errors.hpp"
#include "rovlab/storage/jobs.hpp"

namespace rovlab::app {

double parse_timeout(const nlohmann::json& v, const std::string& field) {
  char range[96];
  std::snprintf(range, sizeof range, "timeout_s is a time limit in [%g, %g] seconds", storage::kMinTimeout,
                storage::kMaxTimeout);
  if (!v.is_number()) throw invalid("invalid_option", range, field);
  const double t = v.get<double>();
  if (!std::isfinite(t) || t < storage::kMinTimeout || t > storage::kMaxTimeout)
    throw invalid("invalid_option", range, field);
  return t;
}

std::vector<storage::QueuedJob> jobs_on_end(const std::string& operator_kind, const std::string& status) {
  if (operator_kind != "human" || status != "completed") return {};
  return {{"identify", R"({"method":"time"})", "auto"}, {"identify", R"({"method":"frequency"})", "auto"}};
}

}  // namespace rovlab::app
