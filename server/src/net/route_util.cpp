// The routes' shared plumbing (route_util.hpp).
#include "route_util.hpp"

#include <charconv>
#include <iostream>

#include "rovlab/app/errors.hpp"
#include "rovlab/io/documents.hpp"

namespace rovlab::net {

int int_param(const std::string& name, const std::string& v, int lo, int hi) {
  int out = 0;
  const auto r = std::from_chars(v.data(), v.data() + v.size(), out);
  if (r.ec != std::errc() || r.ptr != v.data() + v.size() || out < lo || out > hi)
    throw HttpError(400, "invalid_parameter",
                    name + " must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]",
                    name);
  return out;
}

void no_query(const Target& t) {
  if (!t.query.empty())
    throw HttpError(400, "invalid_parameter", "unknown query parameter '" + t.query[0].first + "'",
                    t.query[0].first);
}

void require_method(const HttpRequest& req, std::initializer_list<const char*> allowed) {
  for (const char* m : allowed)
    if (req.method == m || (req.method == "HEAD" && std::string_view(m) == "GET")) return;
  std::string allow;
  for (const char* m : allowed) allow += (allow.empty() ? "" : ", ") + std::string(m);
  throw HttpError(405, "method_not_allowed", req.method + " is not allowed here; allowed: " + allow, {}, allow);
}

namespace {

int status_of(app::ServiceError::Kind k) {
  switch (k) {
    case app::ServiceError::Kind::kInvalid: return 400;
    case app::ServiceError::Kind::kNotFound: return 404;
    case app::ServiceError::Kind::kConflict: return 409;
    case app::ServiceError::Kind::kUnavailable: return 503;
  }
  return 500;
}

}  // namespace

HttpResponse error_for(const std::exception_ptr& e) {
  try {
    std::rethrow_exception(e);
  } catch (const HttpError& x) {
    HttpResponse r = error_response(x.status(), x.code(), x.what(), x.field());
    if (x.status() == 405 && !x.allow().empty()) r.headers.emplace_back("Allow", x.allow());
    return r;
  } catch (const app::ServiceError& x) {
    return error_response(status_of(x.kind()), x.code(), x.what(), x.field());
  } catch (const io::DocumentError& x) {
    return error_response(400, "invalid_document", x.what(), x.field());
  } catch (const ModelError& x) {
    return error_response(400, "invalid_document", x.what(), x.field());
  } catch (const std::exception& x) {
    // the log gets the detail; the client a stable document (a storage failure its code)
    const ErrorAnswer a = answer_for(x);
    return error_response(a.status, a.code, a.message);
  } catch (...) {
    std::cerr << "rovlab: internal error (not a std::exception)" << std::endl;
  }
  return error_response(500, "internal", "internal server error");
}

}  // namespace rovlab::net
