// The options every job request shares, and the jobs a run's end queues by itself
// (server/src/app/job_options.cpp), in process.
#include "rovlab/app/job_options.hpp"

#include <gtest/gtest.h>

#include "rovlab/app/errors.hpp"
#include "rovlab/storage/jobs.hpp"

namespace rovlab::app {
namespace {

TEST(JobsOnEnd, APersonsCompletedRunIsIdentifiedInBothDomains) {
  const auto jobs = jobs_on_end("human", "completed");
  ASSERT_EQ(jobs.size(), 2u);
  EXPECT_EQ(jobs[0].kind, "identify");
  EXPECT_EQ(jobs[0].options_json, R"({"method":"time"})");
  EXPECT_EQ(jobs[1].kind, "identify");
  EXPECT_EQ(jobs[1].options_json, R"({"method":"frequency"})");
  for (const auto& j : jobs) {
    EXPECT_EQ(j.origin, "auto");
    EXPECT_EQ(j.max_attempts, 3);
    // the options are a job request's, as POST /api/jobs takes them
    EXPECT_TRUE(nlohmann::json::parse(j.options_json).is_object());
  }
}

TEST(JobsOnEnd, NoOtherEndAndNoModelRunQueuesAnything) {
  for (const char* status : {"aborted", "failed", "interrupted", "running"})
    EXPECT_TRUE(jobs_on_end("human", status).empty()) << status;
  // a batch's model runs are identified with the batch's own options (JobStore::complete_simulation)
  EXPECT_TRUE(jobs_on_end("model", "completed").empty());
  EXPECT_TRUE(jobs_on_end("", "completed").empty());
}

TEST(ParseTimeout, SecondsWithinTheStoresBoundsOrAnErrorNamingTheField) {
  EXPECT_EQ(parse_timeout(nlohmann::json(60), "/timeout_s"), 60.0);
  EXPECT_EQ(parse_timeout(nlohmann::json(storage::kMinTimeout), "/timeout_s"), storage::kMinTimeout);
  EXPECT_EQ(parse_timeout(nlohmann::json(storage::kMaxTimeout), "/timeout_s"), storage::kMaxTimeout);
  for (const auto& bad : {nlohmann::json(0), nlohmann::json(-1), nlohmann::json(storage::kMaxTimeout * 2),
                          nlohmann::json("60"), nlohmann::json(nullptr)}) {
    try {
      parse_timeout(bad, "/jobs/0/timeout_s");
      ADD_FAILURE() << "accepted " << bad.dump();
    } catch (const ServiceError& e) {
      EXPECT_EQ(e.kind(), ServiceError::Kind::kInvalid);
      EXPECT_EQ(e.code(), "invalid_option");
      EXPECT_EQ(e.field(), "/jobs/0/timeout_s");
    }
  }
}

}  // namespace
}  // namespace rovlab::app
