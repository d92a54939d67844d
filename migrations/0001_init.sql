-- 0001: runs, their samples (chunks of the binary sample record) and every joystick input.
-- Applied once, in a transaction, by the migration runner (server/src/storage/migrate.cpp),
-- which records the version in schema_migrations.

CREATE TABLE runs (
  id            TEXT PRIMARY KEY,
  status        TEXT NOT NULL
                CHECK (status IN ('running', 'completed', 'aborted', 'interrupted', 'failed')),
  scenario_name TEXT NOT NULL,
  camera        TEXT NOT NULL CHECK (camera IN ('inboard', 'external')),
  operator      TEXT NOT NULL CHECK (operator IN ('human', 'model')),
  participant   TEXT,
  scenario_json TEXT NOT NULL,          -- scenario_to_json of what ran
  summary_json  TEXT,                   -- summary_to_json, updated at every checkpoint
  live_json     TEXT,                   -- live-session statistics (measured delay, drops, ...)
  error         TEXT,                   -- the numerical failure of a failed run
  created_at    REAL NOT NULL,          -- [Unix ms]
  ended_at      REAL,                   -- [Unix ms]; NULL while running
  duration      REAL NOT NULL DEFAULT 0 -- simulated time stored [s]
);
CREATE INDEX runs_by_created ON runs (created_at DESC);
CREATE INDEX runs_by_status ON runs (status);

-- the samples of a run in chunks (one per checkpoint), each a versioned little-endian BLOB
CREATE TABLE run_samples (
  run_id     TEXT NOT NULL REFERENCES runs (id) ON DELETE CASCADE,
  chunk      INTEGER NOT NULL,
  first_tick INTEGER NOT NULL,
  count      INTEGER NOT NULL,
  data       BLOB NOT NULL,
  PRIMARY KEY (run_id, chunk)
) WITHOUT ROWID;

-- every joystick sample received, with its arrival time
CREATE TABLE run_inputs (
  run_id   TEXT NOT NULL REFERENCES runs (id) ON DELETE CASCADE,
  seq      INTEGER NOT NULL,
  t_client REAL NOT NULL,   -- [Unix ms, client clock]
  t_server REAL NOT NULL,   -- [Unix ms]
  t_sim    REAL NOT NULL,   -- [s]
  surge    REAL NOT NULL,
  sway     REAL NOT NULL,
  yaw      REAL NOT NULL,
  PRIMARY KEY (run_id, seq)
) WITHOUT ROWID;
