// Static files of web/: a request target mapped to a file that cannot be outside the root.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

namespace rovlab::net {

// percent-decodes a URL component; nullopt if malformed (bad escape) or it decodes to a NUL
std::optional<std::string> url_decode(std::string_view s, bool plus_is_space = false);

// The file under root that target (path part of a request target, still encoded) names, or
// nullopt when it is not a regular file under root: ".." segments, backslashes, NUL, symlinks
// that lead out, and missing files are all refused. "/" and folders mean their index.html.
std::optional<std::filesystem::path> resolve_static(const std::filesystem::path& root,
                                                    std::string_view target);

// Content-Type by extension
std::string_view mime_type(const std::filesystem::path& p);

}  // namespace rovlab::net
