// Files embedded in the binary at build time (cmake/embed.cmake): presets and migrations.
#pragma once

#include <span>
#include <string_view>

namespace rovlab::io {

struct EmbeddedFile {
  std::string_view name;      // base file name, e.g. "bluerov2_heavy.json"
  std::string_view contents;  // the file's bytes
};

std::span<const EmbeddedFile> embedded_vehicles();   // server/presets/vehicles/*.json
std::span<const EmbeddedFile> embedded_scenarios();  // server/presets/scenarios/*.json
std::span<const EmbeddedFile> embedded_migrations(); // migrations/*.sql, in file-name order
std::span<const EmbeddedFile> embedded_pg_migrations(); // migrations/pg/*.sql (their PostgreSQL twins)

}  // namespace rovlab::io
