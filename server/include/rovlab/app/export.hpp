// An experiment's export (issue 15; docs/EXPERIMENTS.md "Data rights and export"): every table
// of its data as tidy CSV files (one observation a row, long format where a table has many
// values per unit) deflated into one zip with a data dictionary describing every column of
// every file. Built from one read snapshot (storage::ExportReader); no SQL and no HTTP here.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "rovlab/storage/data_rights.hpp"

namespace rovlab::app {

struct ExportArchive {
  std::string filename;  // "<name>-<id>.zip", the name reduced to [A-Za-z0-9._-]
  std::string zip;       // the archive
};

// the files, in the order they are in the zip
const std::vector<std::string>& export_files();

// none when there is no such experiment; now_ms: the files' time in the zip
std::optional<ExportArchive> export_experiment(storage::ExportReader& reader, const std::string& experiment_id,
                                               double now_ms);

}  // namespace rovlab::app
