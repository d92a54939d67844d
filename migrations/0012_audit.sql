-- 0012: the audit log of data rights (issue 15; docs/EXPERIMENTS.md "Data rights and export").
-- One row per withdrawal by a participant or deletion by the experimenter, written in the same
-- transaction as the deletion it records (both or neither). It says what was removed and by
-- whom — the action, the experiment, the participant's code, the ids of the runs and how many
-- rows of each kind — and never holds the removed data themselves. It has no foreign keys: it
-- outlives what it records.
CREATE TABLE audit_log (
  id            INTEGER PRIMARY KEY AUTOINCREMENT,
  at            REAL NOT NULL,                  -- [Unix ms]
  action        TEXT NOT NULL
                CHECK (action IN ('withdraw', 'delete_participant', 'delete_run', 'delete_experiment')),
  "by"          TEXT NOT NULL CHECK ("by" IN ('participant', 'admin')),
  experiment_id TEXT,
  participant   TEXT,                           -- the participant's code (never their external id)
  run_ids_json  TEXT NOT NULL DEFAULT '[]',     -- the ids of the runs deleted
  counts_json   TEXT NOT NULL DEFAULT '{}'      -- {"runs": n, "samples": n, "inputs": n, ...}
);
CREATE INDEX audit_log_by_at ON audit_log (at DESC, id DESC);
