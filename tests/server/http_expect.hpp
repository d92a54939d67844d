// What the server tests of the REST API share beyond the client (test_client.hpp): the error
// document of an answer, polling a resource until it reaches a state, and a job's final states.
// Header-only, with GoogleTest's assertions.
#pragma once

#include <gtest/gtest.h>

#include <chrono>
#include <functional>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "test_client.hpp"

namespace rovlab::test {

// a call with `who` as the bearer credential (an admin key, an access code, a session token), or
// none when it is empty
inline HttpResult call(unsigned short port, const std::string& method, const std::string& target,
                       const std::string& who, const std::string& body = {}) {
  if (who.empty()) return http(port, method, target, body);
  return http(port, method, target, body, {{"Authorization", "Bearer " + who}});
}

// the error document of an HTTP answer: status, code, a message, and (when given) the field
inline void expect_error(const HttpResult& r, int status, const std::string& code, const std::string& field = {}) {
  EXPECT_EQ(r.status, status) << r.body;
  const json b = r.body_json();
  ASSERT_TRUE(b.is_object() && b.contains("error")) << r.body;
  EXPECT_EQ(b["error"]["code"], code) << r.body;
  EXPECT_FALSE(b["error"].value("message", "").empty());
  if (!field.empty()) {
    EXPECT_EQ(b["error"].value("field", ""), field) << r.body;
  }
}

// GET target (with `Authorization: Bearer key`) every 100 ms until pred(its 200 body) holds or the
// bound passes; the last 200 body (null if none came)
inline json poll_until(unsigned short port, const std::string& key, const std::string& target,
                       const std::function<bool(const json&)>& pred, std::chrono::seconds bound) {
  const auto deadline = std::chrono::steady_clock::now() + bound;
  json last;
  while (std::chrono::steady_clock::now() < deadline) {
    const HttpResult r = http(port, "GET", target, {}, {{"Authorization", "Bearer " + key}});
    if (r.status == 200) {
      last = r.body_json();
      if (pred(last)) return last;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return last;
}

// requests with the admin key the test's server was started with (`--admin-key`): api(port,
// method, target[, body]) and api.poll_until(port, target, pred[, bound])
struct AdminApi {
  std::string key;
  std::chrono::seconds bound{60};  // poll_until's default

  HttpResult operator()(unsigned short port, const std::string& method, const std::string& target,
                        const std::string& body = {}) const {
    return http(port, method, target, body, {{"Authorization", "Bearer " + key}});
  }
  json poll_until(unsigned short port, const std::string& target, const std::function<bool(const json&)>& pred) const {
    return test::poll_until(port, key, target, pred, bound);
  }
  json poll_until(unsigned short port, const std::string& target, const std::function<bool(const json&)>& pred,
                  std::chrono::seconds within) const {
    return test::poll_until(port, key, target, pred, within);
  }
};

// each request ("METHOD /target", with api's key) answered with the same error document
inline void expect_errors(const AdminApi& api, unsigned short port, int status, const std::string& code,
                          const std::vector<std::string>& requests) {
  for (const auto& q : requests) {
    SCOPED_TRACE(q);
    const auto sp = q.find(' ');
    expect_error(api(port, q.substr(0, sp), q.substr(sp + 1)), status, code, "");
  }
}

// the same, each error naming its field: {request, field}
inline void expect_field_errors(const AdminApi& api, unsigned short port, int status, const std::string& code,
                                const std::vector<std::pair<std::string, std::string>>& requests) {
  for (const auto& [q, field] : requests) {
    SCOPED_TRACE(q);
    const auto sp = q.find(' ');
    expect_error(api(port, q.substr(0, sp), q.substr(sp + 1)), status, code, field);
  }
}

// a job that will not change any more: done, failed or cancelled
inline bool job_ended(const json& job) {
  const std::string s = job.value("status", "");
  return s == "done" || s == "failed" || s == "cancelled";
}

}  // namespace rovlab::test
