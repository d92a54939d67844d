// Errors over HTTP (PROTOCOL.md): {"error": {"code", "message", "field"?}} with a fitting status.
// Handlers throw HttpError; the router maps it (and DocumentError, ModelError) to the document.
#pragma once

#include <stdexcept>
#include <string>

namespace rovlab::net {

class HttpError : public std::runtime_error {
 public:
  HttpError(int status, std::string code, const std::string& message, std::string field = {})
      : std::runtime_error(message), status_(status), code_(std::move(code)), field_(std::move(field)) {}
  int status() const { return status_; }
  const std::string& code() const { return code_; }
  const std::string& field() const { return field_; }

 private:
  int status_;
  std::string code_, field_;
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

}  // namespace rovlab::net
