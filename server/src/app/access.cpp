// Who may read what (rovlab/app/access.hpp).
#include "rovlab/app/access.hpp"

#include <string>

#include "rovlab/live/live.hpp"

namespace rovlab::app {

std::optional<storage::ParticipantRecord> participant_of(storage::ExperimentStore& store, std::string_view access_code) {
  if (access_code.size() < storage::kSelectorLength) return std::nullopt;
  std::optional<storage::ParticipantRecord> found;
  // every candidate is compared whole, so the time does not tell which one matched
  for (auto& p : store.candidates(std::string(access_code.substr(0, storage::kSelectorLength))))
    if (live::token_equal(access_code, p.access_code)) found = std::move(p);
  return found;
}

bool may_read_run(const storage::RunHeader& run, std::string_view credential,
                  const std::function<std::optional<storage::ParticipantRecord>()>& participant) {
  // the session that recorded it
  if (run.session_token && live::token_equal(credential, *run.session_token)) return true;
  // the participant who ran it as a trial (a free run carries no experiment and is not theirs)
  if (!run.experiment_id || !run.participant || !participant) return false;
  const auto p = participant();
  return p && p->experiment_id == *run.experiment_id && p->code == *run.participant;
}

}  // namespace rovlab::app
