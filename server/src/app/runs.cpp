// The documents of a stored run; see rovlab/app/runs.hpp.
#include "rovlab/app/runs.hpp"

#include "rovlab/io/json_parse.hpp"

namespace rovlab::app {

using nlohmann::json;

namespace {

template <typename T>
json or_null(const std::optional<T>& v) {
  return v ? json(*v) : json(nullptr);
}

}  // namespace

json run_header_json(const storage::RunHeader& h) {
  return {{"id", h.id},
          {"status", h.status},
          {"scenario_name", h.scenario_name},
          {"camera", h.camera},
          {"operator", h.operator_kind},
          {"participant", or_null(h.participant)},
          {"experiment_id", or_null(h.experiment_id)},
          {"trial_index", or_null(h.trial_index)},
          {"created_at", h.created_at},
          {"ended_at", or_null(h.ended_at)},
          {"duration", h.duration},
          {"summary", io::parsed_or_null(h.summary_json)}};
}

json run_inputs_json(const std::vector<storage::InputRecord>& inputs) {
  json arr = json::array();
  for (const auto& in : inputs)
    arr.push_back({{"seq", in.seq},
                   {"t_client", in.t_client},
                   {"t_server", in.t_server},
                   {"t_sim", in.t_sim},
                   {"tick", or_null(in.tick)},
                   {"axes", {in.axes[0], in.axes[1], in.axes[2]}}});
  return arr;
}

io::RunData run_data(const storage::StoredRun& run) {
  io::RunData d;
  d.scenario = io::parse_json_or_discarded(run.scenario_json);
  if (d.scenario.is_discarded()) d.scenario = nullptr;
  d.operator_kind = run.header.operator_kind;
  d.samples = run.samples;
  return d;
}

json run_document(const storage::StoredRun& run, const std::vector<storage::InputRecord>& inputs) {
  json doc = io::run_to_json(run_data(run));
  // the header's fields; its summary (the stored one) only when there is one, else the samples'
  const json h = run_header_json(run.header);
  for (const auto& [k, v] : h.items())
    if (k != "summary" || run.header.summary_json) doc[k] = v;
  doc["error"] = or_null(run.header.error);
  doc["live"] = io::parsed_or_null(run.header.live_json);
  doc["inputs"] = run_inputs_json(inputs);
  return doc;
}

}  // namespace rovlab::app
