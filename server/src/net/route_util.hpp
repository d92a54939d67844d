// The routes' shared plumbing: query parameters, the method check whose 405 names the route's
// own methods, and work on the blocking pool with every exception mapped to its error document.
#pragma once

#include <boost/asio/post.hpp>
#include <exception>
#include <initializer_list>
#include <string>
#include <utility>

#include "rovlab/net/errors.hpp"
#include "rovlab/net/router.hpp"

namespace rovlab::net {

// a query parameter that is an integer in [lo, hi] (HttpError 400 invalid_parameter naming it)
int int_param(const std::string& name, const std::string& v, int lo, int hi);
// HttpError 400 invalid_parameter if the request has any query parameter
void no_query(const Target& t);
// HttpError 405 method_not_allowed (with Allow: these methods) unless the request's method is
// one of them; HEAD goes wherever GET does
void require_method(const HttpRequest& req, std::initializer_list<const char*> allowed);

// the error document of an exception: HttpError as it says (405 with its Allow header),
// app::ServiceError by its kind, io::DocumentError and ModelError 400 invalid_document; anything
// else 500 internal, its text logged and never sent
HttpResponse error_for(const std::exception_ptr& e);

// replies fn()'s response, or the error document of what it threw
template <class F>
void guarded(F&& fn, const Router::Reply& reply) {
  HttpResponse r;
  try {
    r = fn();
  } catch (...) {
    r = error_for(std::current_exception());
  }
  reply(std::move(r));
}

// the same on the blocking pool (database reads, scenario building): never on an I/O thread
template <class F>
void on_blocking(const RouterContext& ctx, F fn, Router::Reply reply) {
  boost::asio::post(ctx.blocking, [fn = std::move(fn), reply = std::move(reply)]() mutable { guarded(fn, reply); });
}

}  // namespace rovlab::net
