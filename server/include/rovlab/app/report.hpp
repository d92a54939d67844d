// An experiment's report (the paper's Tables 1-3, per participant and over participants): a
// pure function of the runs and their identification results (server/src/app/report.cpp): no SQL,
// no sockets.
#pragma once

#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

namespace rovlab::app {

// one identification job of a run, as the report reads it
struct ReportJob {
  std::string domain;                     // "time" | "frequency" (the job's method)
  std::string status;                     // queued | running | done | failed | cancelled
  std::int64_t id = 0;                    // newer jobs have larger ids
  nlohmann::json result;                  // the ident_json document when done, else null
};

struct ReportRun {
  std::string participant;                // the participant's code
  std::string camera;                     // "inboard" | "external"
  std::int64_t trial_index = 0;
  std::string run_id, status;             // only completed runs enter the tables
  std::vector<ReportJob> jobs;
};

// The experiment's report (docs/EXPERIMENTS.md): {"participants": [{"code", "table1",
// "table2", "table3", "manual_control", "jobs", "runs_completed"}], "overall": {"table1",
// "table2", "table3", "manual_control"}, "pending_jobs", "failed_jobs"}. "manual_control" has a
// row per camera and mode only where some run's identification result carries a
// manual_control object (multisine forcing, issue 14): empty for an experiment without. `cameras` gives the cameras (and their order) the tables have
// rows for; `participants` the codes (and their order). Per participant, a row is the mean over
// that participant's completed runs with a done job of the row's domain; over participants, the
// mean of the participants' values with their sample standard deviation ("*_sd") and a
// Student-t 95% interval of the mean ("*_ci95"), null with fewer than two.
nlohmann::json report(const std::vector<std::string>& cameras, const std::vector<std::string>& participants,
                      const std::vector<ReportRun>& runs);

// the report as CSV, one value a line: table (table1..3, manual_control), participant
// ("overall" for the overall rows), camera, domain, mode, quantity, value, sd, ci95_lo,
// ci95_hi, unit, runs, participants
std::string report_csv(const nlohmann::json& report);

// one NASA-TLX answered after a (non-practice) trial, joined to that trial's camera
struct TlxAnswer {
  std::string participant, camera;
  std::optional<double> raw, weighted;
  std::map<std::string, double> subscales;  // mental, physical, ... as answered (0..100)
};
// adds the NASA-TLX rows to a report: per participant ("tlx" of each participants[] entry: per
// camera the mean over their answers of raw_tlx, weighted_tlx and each subscale, with `answers`)
// and overall ("tlx" of overall, and the report's top-level "tlx": per camera the mean of the
// participants' values, raw_tlx_sd, raw_tlx_ci95 (Student-t; null with fewer than two), the
// same for weighted_tlx, subscales {mental: mean, ...}, participants, answers). Rows exist for
// every camera; a camera nobody answered for has nulls.
void add_tlx(nlohmann::json& report, const std::vector<std::string>& cameras,
             const std::vector<std::string>& participants, const std::vector<TlxAnswer>& answers);

// the two-sided 95% quantile of Student's t with df degrees of freedom (df >= 1)
double t975(int df);

}  // namespace rovlab::app
