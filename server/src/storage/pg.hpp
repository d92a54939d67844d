// The PostgreSQL connection (libpq), behind storage::Db: private to the storage layer.
#pragma once

#include <memory>
#include <string>

#include "rovlab/storage/storage.hpp"

namespace rovlab::storage {

// a connection to a PostgreSQL server by libpq's URI (postgresql://user@host:port/db?...);
// throws Error (kBusy) when the server cannot be reached
std::unique_ptr<Db> open_postgres(const std::string& uri, bool read_only);

}  // namespace rovlab::storage
