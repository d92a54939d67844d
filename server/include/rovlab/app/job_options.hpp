// Options every job request shares (POST /api/jobs, a batch's jobs).
#pragma once

#include <nlohmann/json.hpp>
#include <string>

namespace rovlab::app {

// a job's timeout_s in [storage::kMinTimeout, storage::kMaxTimeout] seconds; ServiceError
// kInvalid invalid_option at `field` otherwise
double parse_timeout(const nlohmann::json& v, const std::string& field);

}  // namespace rovlab::app
