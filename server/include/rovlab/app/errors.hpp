// What a service refuses, said without HTTP: the kind of refusal (the net layer maps it to a
// status), the stable error code of PROTOCOL.md and a message that names the field.
#pragma once

#include <stdexcept>
#include <string>

namespace rovlab::app {

class ServiceError : public std::runtime_error {
 public:
  enum class Kind {
    kInvalid,      // the request is wrong (HTTP 400)
    kNotFound,     // what it names does not exist (404)
    kConflict,     // it cannot be done in the state things are in (409)
    kUnavailable,  // not now: the server lacks the part or the capacity (503)
  };
  ServiceError(Kind kind, std::string code, const std::string& message, std::string field = {})
      : std::runtime_error(message), kind_(kind), code_(std::move(code)), field_(std::move(field)) {}
  Kind kind() const { return kind_; }
  const std::string& code() const { return code_; }
  // a JSON pointer into the request body, or the name of a query parameter; empty if none
  const std::string& field() const { return field_; }

 private:
  Kind kind_;
  std::string code_, field_;
};

// 400 with this code at this field
inline ServiceError invalid(std::string code, const std::string& message, std::string field = {}) {
  return {ServiceError::Kind::kInvalid, std::move(code), message, std::move(field)};
}

}  // namespace rovlab::app
