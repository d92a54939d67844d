// The simulate job: one combination of a batch (POST /api/batches). Runs the scenario with the
// model operator at full speed (not in real time, as `rovlab simulate` does), stores the run
// through the normal Storage writer (operator "model", the batch's id) and hands back what the
// worker records: the run's id, its summary, and the identification to queue for it.
#include <chrono>
#include <future>
#include <nlohmann/json.hpp>

#include "rovlab/core/clock.hpp"
#include "rovlab/core/operator.hpp"
#include "rovlab/core/simulation.hpp"
#include "rovlab/io/documents.hpp"
#include "rovlab/jobs/jobs.hpp"
#include "rovlab/io/json_parse.hpp"
#include "rovlab/io/run_io.hpp"

namespace rovlab::jobs {

using nlohmann::json;

namespace {

// ticks between progress reports (and time-limit checks): a few ms of simulation each
constexpr std::int64_t kReportEvery = 200;

}  // namespace

std::optional<SimulationOutcome> run_simulate_job(storage::Storage& writer, const storage::JobRecord& job,
                                                  const std::function<bool(double)>& progress) {
  const json o = io::parse_json_or_discarded(job.options_json);
  if (!o.is_object() || !o.contains("scenario") || !o["scenario"].is_object() || !o.contains("index") ||
      !o["index"].is_number_integer())
    throw BadJobOptions("/", "a simulate job's options are {index, scenario, parameters, identify}");
  if (!job.batch_id) throw BadJobOptions("/batch_id", "a simulate job belongs to a batch");
  const std::int64_t index = o["index"].get<std::int64_t>();
  const Scenario sc = io::parse_scenario(o["scenario"]);  // checked when the batch was accepted

  ModelOperator op(sc.model_operator, sc.controller.h);
  Simulation sim(sc, &op);
  const auto t0 = std::chrono::steady_clock::now();
  const double total = double(std::max<std::int64_t>(1, sim.total_ticks()));
  if (!progress(0.0)) return std::nullopt;
  try {
    while (sim.step()) {
      if (sim.tick() % kReportEvery == 0 && !progress(0.9 * double(sim.tick()) / total)) return std::nullopt;
    }
  } catch (const SimulationError& e) {
    sim.fail(e.what());  // stored as a failed run, with the record up to the failure
  }
  const Summary summary = sim.summary();
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!progress(0.9)) return std::nullopt;

  // the run, through the writer like a live session's (the attempt in the id: a retry after a
  // crash between storing and recording never collides with what the first attempt stored)
  const std::string run_id = storage::batch_run_id(*job.batch_id, index, job.id, job.attempts);
  const json summary_json = io::summary_to_json(summary);
  const std::string summary_text = summary_json.dump();  // the run's summary and the job's headline
  storage::RunStart start;
  start.id = run_id;
  start.scenario_name = sc.name;
  start.camera = sc.camera == Camera::kInboard ? "inboard" : "external";
  start.operator_kind = "model";
  start.scenario_json = io::scenario_to_json(sc).dump();
  start.created_at = wall_clock_ms();
  start.batch_id = job.batch_id;
  storage::RunAppend a;
  a.id = run_id;
  a.samples = sim.record();
  a.summary_json = summary_text;
  a.duration = summary.duration;
  storage::RunEnd end;
  end.status = summary.failed ? "failed" : "completed";
  end.ended_at = wall_clock_ms();
  if (summary.failed) end.error = summary.error;
  end.live_json = json({{"batch", {{"batch_id", *job.batch_id},
                                   {"job_id", job.id},
                                   {"index", index},
                                   {"parameters", o.value("parameters", json::object())},
                                   {"wall_time_s", wall}}}})
                      .dump();
  auto started = std::make_shared<std::promise<bool>>();
  auto finished = std::make_shared<std::promise<bool>>();
  auto started_ok = started->get_future();
  auto finished_ok = finished->get_future();
  writer.start_run(std::move(start), [started](bool ok) { started->set_value(ok); });
  writer.finish_run(std::move(a), std::move(end), [finished](bool ok) { finished->set_value(ok); });
  if (finished_ok.wait_for(std::chrono::seconds(120)) != std::future_status::ready)
    throw std::runtime_error("the run was not written within 120 s");
  const bool started_stored = started_ok.get(), finished_stored = finished_ok.get();
  if (!started_stored || !finished_stored) {
    // the row, if it was written, must not stay `running` with a part of the record: marked
    // failed with a small write (it may pass where the samples did not)
    const storage::Failure f = writer.health().last_failure.value_or(storage::Failure::kOther);
    if (started_stored) writer.fail_run(run_id, RunNotStored(f).what(), wall_clock_ms());
    throw RunNotStored(f);
  }

  SimulationOutcome out;
  out.run_id = run_id;
  out.attempts_prefix = storage::batch_run_prefix(*job.batch_id, index, job.id);
  out.result_json = json({{"run_id", run_id},
                          {"status", summary.failed ? "failed" : "completed"},
                          {"summary", summary_json},
                          {"wall_time_s", wall}})
                        .dump();
  out.headline_json = summary_text;
  // a failed run has nothing to identify
  if (!summary.failed && o.contains("identify") && o["identify"].is_object())
    out.identify_options = o["identify"].dump();
  return out;
}

}  // namespace rovlab::jobs
