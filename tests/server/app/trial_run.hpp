// The stored run the in-process app tests read (access_test.cpp, runs_test.cpp): run r1, trial
// of participant P01 in experiment e1, recorded by a live session with its token.
#pragma once

#include <string>

#include "rovlab/storage/storage.hpp"

namespace rovlab::test {

// its header: the token is 64 times `token_char`; the other fields are the caller's
inline storage::RunHeader trial_run_header(char token_char) {
  storage::RunHeader h;
  h.id = "r1";
  h.participant = "P01";
  h.experiment_id = "e1";
  h.session_token = std::string(64, token_char);
  return h;
}

}  // namespace rovlab::test
