// Errors over HTTP (PROTOCOL.md): {"error": {"code", "message", "field"?}} with a fitting status.
// Handlers throw HttpError; the router maps it (and io::DocumentError, ModelError) to the document.
#pragma once

#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <string_view>

#include "rovlab/io/json_parse.hpp"

namespace rovlab::net {

class HttpError : public std::runtime_error {
 public:
  // allow: for a 405, the methods the resource takes (its Allow header)
  HttpError(int status, std::string code, const std::string& message, std::string field = {},
            std::string allow = {})
      : std::runtime_error(message),
        status_(status),
        code_(std::move(code)),
        field_(std::move(field)),
        allow_(std::move(allow)) {}
  int status() const { return status_; }
  const std::string& code() const { return code_; }
  const std::string& field() const { return field_; }
  const std::string& allow() const { return allow_; }

 private:
  int status_;
  std::string code_, field_, allow_;
};

// the JSON error document
std::string error_body(const std::string& code, const std::string& message,
                       const std::string& field = {});

// What an exception that no handler turned into an HttpError is answered with (PROTOCOL.md
// "Storage errors"): a database failure gets its documented code, anything else 500 internal.
// The exception's text goes to the log only.
//   SQLITE_FULL                         503 storage_full
//   SQLITE_IOERR, CANTOPEN, READONLY,   503 storage_unavailable
//     BUSY, LOCKED
//   SQLITE_CORRUPT, NOTADB              500 storage_corrupt
//   a run whose chunks do not join      500 run_damaged (the message says where)
//   anything else                       500 internal
struct ErrorAnswer {
  int status = 500;
  std::string code = "internal";
  std::string message = "internal server error";
};
ErrorAnswer answer_for(const std::exception& e);

// A request body as JSON (rovlab::io::parse_json: at most io::kMaxJsonDepth levels); otherwise 400
// invalid_json saying why: "the body is not valid JSON (...)" or "the body nests ... deeper
// than 64 levels (the limit)".
inline nlohmann::json parse_json_body(std::string_view body) {
  try {
    return io::parse_json(body);
  } catch (const io::JsonParseError& e) {
    const std::string why = e.what();  // "it ...": the body is its subject
    throw HttpError(400, "invalid_json",
                    e.too_deep() ? "the body " + why.substr(3) : std::string("the body is not valid JSON"));
  }
}

}  // namespace rovlab::net
