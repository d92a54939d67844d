// Options every job request shares (POST /api/jobs, a batch's jobs).
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "rovlab/storage/storage.hpp"

namespace rovlab::app {

// a job's timeout_s in [storage::kMinTimeout, storage::kMaxTimeout] seconds; ServiceError
// kInvalid invalid_option at `field` otherwise
double parse_timeout(const nlohmann::json& v, const std::string& field);

// The jobs a run's end queues without anyone asking, in the transaction that stores the end
// (storage::RunEnd::jobs): a run that ends completed with a person at the joystick
// (operator_kind "human") is identified in the time and in the frequency domain, origin "auto",
// every other option at its default (the window, all three modes, the delays and structures
// estimated for a person: jobs::identify_job). Any other end, or a model operator's run (a
// batch queues its own identification with its options), queues nothing.
std::vector<storage::QueuedJob> jobs_on_end(const std::string& operator_kind, const std::string& status);

}  // namespace rovlab::app
