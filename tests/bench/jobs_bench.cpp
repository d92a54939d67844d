// Job throughput of `rovlab serve` (issue 5): stores one model-operator run, starts the server
// with --workers N, queues M identification jobs of it over REST and reports identifications per
// second from the first POST until the last job is done. With --batch R it instead POSTs one
// batch of R combinations (R seeds of paper_marks_inboard, `duration` s each, identified with
// `method` and `plant`; --method none: not identified) and reports runs simulated, stored and
// identified per second from the POST until the batch is done.
// With --worker-processes P the server runs no workers and P `rovlab worker` processes (each
// --workers N threads) do the jobs; with --postgres BASE (postgresql://USER@HOST:PORT) all of it
// runs on a new PostgreSQL database made there instead of an SQLite file (issue 16).
//   jobs_bench [--workers N] [--jobs M] [--duration S] [--method time|frequency|both]
//              [--plant linear|nonlinear] [--batch R] [--worker-processes P] [--postgres BASE]
#include <chrono>
#include <cstdlib>
#include <iostream>
#include <memory>
#include <string>
#include <thread>

#include "../server/test_client.hpp"
#include "rovlab/core/operator.hpp"
#include "rovlab/core/simulation.hpp"
#include "rovlab/io/documents.hpp"
#include "rovlab/io/run_io.hpp"
#include "rovlab/storage/storage.hpp"

using namespace rovlab;
using namespace rovlab::test;

int main(int argc, char** argv) {
  int workers = 1, jobs = 20, batch = 0, processes = 0;
  std::string postgres;
  double duration = 300;
  std::string method = "both", plant = "linear";
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i], v = argv[i + 1];
    if (a == "--workers") workers = std::stoi(v);
    else if (a == "--jobs") jobs = std::stoi(v);
    else if (a == "--duration") duration = std::stod(v);
    else if (a == "--method") method = v;
    else if (a == "--plant") plant = v;
    else if (a == "--batch") batch = std::stoi(v);
    else if (a == "--worker-processes") processes = std::stoi(v);
    else if (a == "--postgres") postgres = v;
    else {
      std::cerr << "jobs_bench: unknown option " << a << "\n";
      return 2;
    }
  }
  if (!postgres.empty()) {
    // the test client's postgres mode: the server, the workers and the seeding on a database of
    // the data folder's own on that server (dropped with the folder)
    setenv("ROVLAB_TEST_BACKEND", "postgres", 1);
    setenv("ROVLAB_TEST_POSTGRES", postgres.c_str(), 1);
  }
  TempDir dir;
  const std::string key = "jobs-bench-admin-key-0123456789";
  // the server's own workers, or none and P worker processes
  const std::vector<std::string> serve_args = {"--workers", std::to_string(processes > 0 ? 0 : workers),
                                               "--admin-key", key};
  std::vector<std::unique_ptr<WorkerProcess>> pool;
  auto start_workers = [&] {
    for (int i = 0; i < processes; ++i)
      pool.push_back(std::make_unique<WorkerProcess>(
          dir.path(), std::vector<std::string>{"--workers", std::to_string(workers), "--poll", "0.05"}));
  };
  const std::string who = (processes > 0 ? std::to_string(processes) + " worker processes x " : std::string("")) +
                          std::to_string(workers) + " workers, " + (postgres.empty() ? "SQLite" : "PostgreSQL");
  const std::vector<std::pair<std::string, std::string>> auth{{"Authorization", "Bearer " + key}};
  if (batch > 0) {
    ServerProcess server(dir.path(), serve_args);
    start_workers();
    json body = {{"scenarios", {"paper_marks_inboard"}},
                 {"duration", duration},
                 {"sweep", {{"seed", {{"from", 1}, {"to", batch}}}}}};
    if (method == "none") body["identify"] = false;
    else body["identify"] = {{"method", method}, {"plant", plant}};
    const auto t0 = std::chrono::steady_clock::now();
    const HttpResult r = http(server.port(), "POST", "/api/batches", body.dump(), auth);
    if (r.status != 201) {
      std::cerr << "jobs_bench: POST /api/batches: " << r.status << " " << r.body << "\n";
      return 1;
    }
    // polled through the list (the batch's document and counts, the newest first: this one),
    // not GET /api/batches/{id}, whose per-combination summary parses every row's JSON: at 50
    // polls a second that was a quarter of the server's CPU, the observer's cost, not the batch's
    const std::int64_t id = r.body_json()["id"].get<std::int64_t>();
    json b;
    for (;;) {
      const json list = http(server.port(), "GET", "/api/batches?limit=1", {}, auth).body_json();
      if (list["batches"].empty() || list["batches"][0]["id"].get<std::int64_t>() != id) {
        std::cerr << "jobs_bench: GET /api/batches?limit=1 does not list batch " << id << "\n";
        return 1;
      }
      b = list["batches"][0];
      if (b.value("status", "") == "done") break;
      std::this_thread::sleep_for(20ms);
    }
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const int sims = b["counts"]["simulate"]["done"].get<int>(), idents = b["counts"]["identify"]["done"].get<int>();
    const int failed = b["counts"]["simulate"]["failed"].get<int>() + b["counts"]["identify"]["failed"].get<int>();
    std::cout << who << ", batch of " << batch << " runs (" << duration << " s each, identify "
              << (method == "none" ? std::string("none") : method + ", " + plant + " plant") << "): " << sims
              << " simulated and stored, " << idents << " identified, " << failed << " failed in " << wall
              << " s = " << double(sims) / wall << " runs/s\n";
    return failed == 0 ? 0 : 1;
  }
  {
    const io::Catalog& cat = io::Catalog::builtin();
    json doc = cat.scenario_document("paper_marks_inboard");
    doc["duration"] = duration;
    const Scenario sc = io::parse_scenario(doc, cat);
    ModelOperator op(sc.model_operator, sc.controller.h);
    Simulation sim(sc, &op);
    const Summary sum = sim.run();
    storage::Storage st(database_target(dir.path()));
    st.start_run({"bench", sc.name, "inboard", "model", std::nullopt, io::scenario_to_json(sc).dump(), now_ms()});
    storage::RunAppend a;
    a.id = "bench";
    a.samples = sim.record();
    a.summary_json = io::summary_to_json(sum).dump();
    a.duration = duration;
    st.finish_run(std::move(a), {"completed", now_ms(), std::nullopt, "{}"});
    if (!st.flush(30s)) return 1;
  }
  ServerProcess server(dir.path(), serve_args);
  start_workers();
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < jobs; ++i) {
    const HttpResult r = http(server.port(), "POST", "/api/jobs",
                              json({{"run_id", "bench"}, {"method", method}, {"plant", plant}}).dump(), auth);
    if (r.status != 201) {
      std::cerr << "jobs_bench: POST /api/jobs: " << r.status << " " << r.body << "\n";
      return 1;
    }
  }
  int done = 0, failed = 0;
  for (;;) {
    done = http(server.port(), "GET", "/api/jobs?status=done&limit=1", {}, auth).body_json()["total"].get<int>();
    failed = http(server.port(), "GET", "/api/jobs?status=failed&limit=1", {}, auth).body_json()["total"].get<int>();
    if (done + failed >= jobs) break;
    std::this_thread::sleep_for(20ms);
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::cout << who << ", " << jobs << " jobs (" << method << ", " << plant << " plant, "
            << duration << " s run): " << done << " done, " << failed << " failed in " << wall << " s = "
            << double(done) / wall << " identifications/s\n";
  return failed == 0 ? 0 : 1;
}
