// Who may read what (PROTOCOL.md, "Authorisation"), as rules on the records: the credential of a
// request is one of the server's admin key, a participant's access code or a live session's
// token, and every secret is compared in constant time (live::token_equal). The net layer finds
// the credential in the request and maps a refusal to 401/403.
#pragma once

#include <functional>
#include <optional>
#include <string_view>

#include "rovlab/storage/experiments.hpp"
#include "rovlab/storage/storage.hpp"

namespace rovlab::app {

// the participant whose access code this is, or none: looked up by its selector (the first
// storage::kSelectorLength characters) and then compared whole in constant time. Reads the
// database.
std::optional<storage::ParticipantRecord> participant_of(storage::ExperimentStore& store, std::string_view access_code);

// May a credential that is not the admin key read this stored run? The token of the session that
// recorded it may; so may the access code of the participant who ran it as a trial of its
// experiment. `participant` finds the participant the credential is the access code of (called
// only when the token does not decide it, since it reads the database).
bool may_read_run(const storage::RunHeader& run, std::string_view credential,
                  const std::function<std::optional<storage::ParticipantRecord>()>& participant);

}  // namespace rovlab::app
