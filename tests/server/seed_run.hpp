// A completed model-operator run stored straight into the data folder's database (DIR/rovlab.db, or
// its PostgreSQL database in postgres mode) before the server starts: a
// run to identify (or to find after a crash) without waiting for a live one in real time. Shared
// by the job, batch and fault tests.
#pragma once

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <stdexcept>
#include <string>

#include "rovlab/core/operator.hpp"
#include "rovlab/core/simulation.hpp"
#include "rovlab/io/documents.hpp"
#include "rovlab/io/run_io.hpp"
#include "rovlab/storage/storage.hpp"
#include "test_client.hpp"

namespace rovlab::test {

// `preset` (paper_marks_inboard) run for `duration` s, and stored as `completed`; returns id.
// With stop_at > 0 only the samples before it are stored (a session stopped early).
inline std::string seed_completed_run(const std::filesystem::path& dir, const std::string& id, double duration,
                                      const std::string& preset = "paper_marks_inboard", double stop_at = -1) {
  const io::Catalog& cat = io::Catalog::builtin();
  nlohmann::json doc = cat.scenario_document(preset);
  doc["duration"] = duration;
  const Scenario sc = io::parse_scenario(doc, cat);
  ModelOperator op(sc.model_operator, sc.controller.h);
  Simulation sim(sc, &op);
  const Summary sum = sim.run();
  storage::Storage st(database_target(dir));
  st.start_run({id, sc.name, sc.camera == Camera::kInboard ? "inboard" : "external", "model", std::nullopt, io::scenario_to_json(sc).dump(), now_ms()});
  storage::RunAppend a;
  a.id = id;
  a.samples = sim.record();
  if (stop_at > 0)
    a.samples.erase(std::find_if(a.samples.begin(), a.samples.end(), [&](const Sample& x) { return x.t >= stop_at; }),
                    a.samples.end());
  a.summary_json = io::summary_to_json(sum).dump();
  a.duration = duration;
  st.finish_run(std::move(a), {"completed", now_ms(), std::nullopt, "{}"});
  if (!st.flush(std::chrono::seconds(10))) throw std::runtime_error("the seeded run " + id + " was not stored in 10 s");
  return id;
}

}  // namespace rovlab::test
