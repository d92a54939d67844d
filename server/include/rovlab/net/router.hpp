// The REST API (PROTOCOL.md, api/openapi.yaml), free of Beast: a request in, a response out,
// answered at once or later from the blocking pool (database reads, scenario building), so the
// I/O threads never wait on the database or on a computation. Handlers stay thin: parse, call
// the registry, the catalog or storage, map the result.
#pragma once

#include <boost/asio/thread_pool.hpp>
#include <filesystem>
#include <functional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "rovlab/io/embedded.hpp"
#include "rovlab/live/live.hpp"
#include "rovlab/storage/storage.hpp"

namespace rovlab::net {
// the API documents served under /api/ (api/openapi.yaml, api/run.schema.json) and /api/ws/
std::span<const io::EmbeddedFile> embedded_api_docs();
std::span<const io::EmbeddedFile> embedded_ws_schemas();
}  // namespace rovlab::net

namespace rovlab::storage {
class JobStore;         // rovlab/storage/jobs.hpp
class ExperimentStore;  // rovlab/storage/experiments.hpp
class DataStore;        // rovlab/storage/data_rights.hpp
}  // namespace rovlab::storage

namespace rovlab::net {

struct HttpRequest {
  std::string method;         // "GET", "POST", ...
  std::string target;         // path and query, as sent
  std::string body;
  std::string authorization;  // the Authorization header, if any
  std::string if_none_match;    // for static files: revalidation by ETag
  std::string accept_encoding;  // for static files: gzip
};

struct HttpResponse {
  int status = 200;
  std::string content_type = "application/json";
  std::string body;
  std::vector<std::pair<std::string, std::string>> headers;  // extra headers
};

HttpResponse json_response(int status, const std::string& body);
HttpResponse error_response(int status, const std::string& code, const std::string& message,
                            const std::string& field = {});

struct RouterContext {
  live::Services& services;
  storage::StorageReaders& readers;
  boost::asio::thread_pool& blocking;  // database reads and scenario building run here
  std::filesystem::path web_root;      // static files; empty: none
  std::string version;                 // rovlab's version, for /api/health
  storage::JobStore* jobs = nullptr;   // the job queue (/api/jobs, runs' identification); may be null
  std::function<void()> wake_workers;  // tells the workers a job was queued
  std::string admin_key;               // Authorization: Bearer <key> for /api/jobs (empty: open)
  storage::ExperimentStore* experiments = nullptr;  // experiments, participants (/api/experiments...)
  storage::DataStore* data = nullptr;  // withdrawal, deletion, the audit log (routes_data.cpp)
};

class Router {
 public:
  using Reply = std::function<void(HttpResponse)>;  // may be called on any thread, once
  explicit Router(RouterContext ctx) : ctx_(std::move(ctx)) {}
  void handle(HttpRequest req, Reply reply);

 private:
  RouterContext ctx_;
};

// splits "a/b?x=1&y=2" into its path and decoded query pairs; HttpError on a bad escape
struct Target {
  std::string path;
  std::vector<std::pair<std::string, std::string>> query;
};
Target parse_target(std::string_view target);

}  // namespace rovlab::net
