// Errors over HTTP (PROTOCOL.md): {"error": {"code", "message", "field"?}} with a fitting status.
// Handlers throw HttpError; the router maps it (and DocumentError, ModelError) to the document.
#pragma once

#include <stdexcept>
#include <string>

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

}  // namespace rovlab::net
