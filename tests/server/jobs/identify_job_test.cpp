// The identification job (server/src/jobs/identify_job.cpp) on a stored run, in process: the fit
// asks its progress hook as it goes, so a cancel or a time limit ends it mid-way, not only at its
// end (a person's fit takes minutes; under a sanitizer, or on a loaded machine, far longer).
#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <vector>

#include "rovlab/jobs/jobs.hpp"
#include "rovlab/storage/storage.hpp"
#include "../seed_run.hpp"

namespace rovlab::jobs {
namespace {

using test::TempDir;

// a slow identification: both domains on the nonlinear plant with the delays estimated (about a
// second in a release build, far longer under ASan); more than one check interval (0.2 s)
storage::JobRecord slow_job(const std::string& run_id) {
  storage::JobRecord job;
  job.id = 1;
  job.kind = "identify";
  job.run_id = run_id;
  job.options_json = R"({"method":"both","plant":"nonlinear","estimate_delays":true})";
  job.status = "running";
  job.attempts = 1;
  return job;
}

TEST(IdentifyJob, TheFitAsksAsItGoesAndACancelEndsItMidWay) {
  TempDir dir;
  const std::string run_id = test::seed_completed_run(dir.path(), "seeded-300", 300.0);
  storage::StorageReader reader(test::database_target(dir.path()));
  // left to run: progress 0.1 and 0.2 before the fit, 0.2 again from within it, 0.95 after it
  std::vector<double> seen;
  const auto done = run_identify_job(reader, slow_job(run_id), [&](double p) {
    seen.push_back(p);
    return true;
  });
  ASSERT_TRUE(done.has_value());
  ASSERT_GE(seen.size(), 4u);
  EXPECT_EQ(seen.front(), 0.1);
  EXPECT_EQ(seen.back(), 0.95);
  const long mid_way = std::count(seen.begin() + 2, seen.end() - 1, 0.2);
  EXPECT_GE(mid_way, 1) << "the fit never asked its hook while it ran";

  // cancelled (the hook says false) at its first check from within the fit: abandoned there
  std::vector<double> cut;
  const auto cancelled = run_identify_job(reader, slow_job(run_id), [&](double p) {
    cut.push_back(p);
    return cut.size() < 3;
  });
  EXPECT_FALSE(cancelled.has_value());
  EXPECT_EQ(cut, (std::vector<double>{0.1, 0.2, 0.2}));  // never reached 0.95: no result was made

  // past its time limit (the hook throws): the exception leaves the fit at once
  int calls = 0;
  EXPECT_THROW(run_identify_job(reader, slow_job(run_id),
                                [&](double) {
                                  if (++calls == 3) throw JobTimedOut("timed out after 0.05 s");
                                  return true;
                                }),
               JobTimedOut);
  EXPECT_EQ(calls, 3);
}

storage::JobRecord time_job(const std::string& run_id) {
  storage::JobRecord job = slow_job(run_id);
  job.options_json = R"({"method":"time"})";
  return job;
}

// issue 14: a multisine run's job carries the manual-control analysis beside the PID; a run
// without forcing functions none; a run too short for the measurement window says why
TEST(IdentifyJob, AMultisineRunsResultCarriesTheManualControlAnalysis) {
  TempDir dir;
  const std::string forced = test::seed_completed_run(dir.path(), "forced", 260.0, "multisine_target_external");
  const std::string marks = test::seed_completed_run(dir.path(), "marks", 120.0);
  const std::string short_run = test::seed_completed_run(dir.path(), "short", 260.0, "multisine_target_external", 150.0);
  storage::StorageReader reader(test::database_target(dir.path()));
  auto result = [&](const std::string& id) {
    const auto done = run_identify_job(reader, time_job(id), [](double) { return true; });
    EXPECT_TRUE(done.has_value());
    return nlohmann::json::parse(done->result_json);
  };
  const nlohmann::json r = result(forced);
  ASSERT_TRUE(r["manual_control"].is_object()) << r.dump().substr(0, 300);
  for (const char* m : {"x", "y", "psi"}) EXPECT_EQ(r["manual_control"]["modes"][m]["points"].size(), 10u) << m;
  EXPECT_GT(r["manual_control"]["elapsed_s"].get<double>(), 0.0);
  EXPECT_TRUE(r.contains("time_domain"));
  EXPECT_FALSE(result(marks).contains("manual_control"));
  const nlohmann::json s = result(short_run);
  ASSERT_TRUE(s.contains("manual_control"));
  EXPECT_TRUE(s["manual_control"].is_null());
  bool said = false;
  for (const auto& w : s["warnings"]) said = said || w.get<std::string>().find("manual-control analysis not made") == 0;
  EXPECT_TRUE(said) << s["warnings"].dump();
}

}  // namespace
}  // namespace rovlab::jobs
