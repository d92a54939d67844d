// Who may do what (PROTOCOL.md, "Authorisation"): the credential of a request is its
// `Authorization: Bearer <credential>` header, one of the server's admin key, a participant's
// access code or a live session's token. Every secret is compared in constant time
// (live::token_equal). 401 `unauthorized`: no credential; 403 `forbidden`: a wrong one, or one
// that does not reach this resource.
#pragma once

#include <optional>
#include <string>
#include <string_view>

#include "rovlab/app/access.hpp"
#include "rovlab/storage/experiments.hpp"
#include "rovlab/live/live.hpp"
#include "rovlab/net/errors.hpp"
#include "rovlab/net/router.hpp"

namespace rovlab::net {

// the credential of `Authorization: Bearer X`, or none (no header, another scheme, empty)
inline std::optional<std::string_view> bearer(const HttpRequest& req) {
  constexpr std::string_view kBearer = "Bearer ";
  const std::string_view a = req.authorization;
  if (!a.starts_with(kBearer) || a.size() == kBearer.size()) return std::nullopt;
  return a.substr(kBearer.size());
}

// an open server (no admin key) lets everyone in as admin, as before keys existed
inline bool is_admin(const RouterContext& ctx, const HttpRequest& req) {
  if (ctx.admin_key.empty()) return true;
  const auto b = bearer(req);
  return b && live::token_equal(*b, ctx.admin_key);
}

// throws 401 without a credential, 403 with one that is not the admin key; `what` names the
// endpoint in the message ("the runs list")
inline void require_admin(const RouterContext& ctx, const HttpRequest& req, const std::string& what) {
  if (is_admin(ctx, req)) return;
  if (!bearer(req))
    throw HttpError(401, "unauthorized",
                    what + ": the header Authorization: Bearer <admin key> is required (the key is printed at "
                           "the server's first start, or set by --admin-key / ROVLAB_ADMIN_KEY)");
  throw HttpError(403, "forbidden", what + ": only the admin key reaches this, and this credential is not it");
}

// the participant whose access code this is, or none (the rule: rovlab/app/access.hpp)
using app::participant_of;

}  // namespace rovlab::net
