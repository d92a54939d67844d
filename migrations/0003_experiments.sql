-- 0003: experiments (a named protocol: an ordered list of trials) and their participants; runs
-- learn which experiment trial they belong to and which session token recorded them.
-- Self-contained: it touches only these tables and runs' new columns (a parallel migration of
-- the job queue may take another number at merge).

CREATE TABLE experiments (
  id            TEXT PRIMARY KEY,            -- opaque, like run ids
  name          TEXT NOT NULL,
  instructions  TEXT NOT NULL DEFAULT '',
  consent       TEXT NOT NULL DEFAULT '',
  break_seconds REAL NOT NULL DEFAULT 30 CHECK (break_seconds >= 0 AND break_seconds <= 600),
  -- [{"index","label","scenario_name","camera","duration","scenario": {scenario_to_json}}]:
  -- the resolved scenario documents, so that a later change of a preset does not alter an
  -- experiment that participants are already running
  trials_json   TEXT NOT NULL,
  created_at    REAL NOT NULL                -- [Unix ms]
);
CREATE INDEX experiments_by_created ON experiments (created_at DESC);

-- The access code is kept as it is, not hashed: it grants running this participant's trials and
-- reading their runs, and whoever can read this file can read those runs directly and also
-- DATA_DIR/admin_key (kept in clear beside it), which grants everything. A hash would protect
-- nothing here, and keeping the code lets an experimenter hand a lost link out again. Look-ups
-- go by the code's first 16 characters (`selector`, not secret enough to matter alone) and then
-- compare the whole code in constant time in the server, never by an SQL equality on the secret.
CREATE TABLE participants (
  id            INTEGER PRIMARY KEY AUTOINCREMENT,
  experiment_id TEXT NOT NULL REFERENCES experiments (id) ON DELETE CASCADE,
  code          TEXT NOT NULL,               -- the experimenter's name for them ("P01")
  selector      TEXT NOT NULL,               -- the first 16 characters of access_code
  access_code   TEXT NOT NULL,               -- the participant's credential (CSPRNG, 256 bits, hex)
  created_at    REAL NOT NULL,               -- [Unix ms]
  UNIQUE (experiment_id, code)
);
CREATE INDEX participants_by_selector ON participants (selector);

-- runs of an experiment's trial: the experiment, the trial's index (runs.participant holds the
-- participant's code); NULL for free runs
ALTER TABLE runs ADD COLUMN experiment_id TEXT REFERENCES experiments (id);
ALTER TABLE runs ADD COLUMN trial_index INTEGER;
-- the token of the live session that recorded the run: it may read its own run afterwards (the
-- link in the `end` message). Kept in clear for the reason given for access codes above; it
-- grants reading this one run.
ALTER TABLE runs ADD COLUMN session_token TEXT;
CREATE INDEX runs_by_experiment ON runs (experiment_id, participant, trial_index);
