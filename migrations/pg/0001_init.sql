-- 0001 (PostgreSQL twin of ../0001_init.sql): runs, their samples (chunks of the binary sample
-- record) and every joystick input. Every migration has such a twin with the same number and
-- the same meaning; the types are PostgreSQL's (double precision for SQLite's REAL, bigint for
-- INTEGER, bytea for BLOB). The documents stay text, not jsonb: jsonb would reorder their keys
-- and the API returns them byte for byte as they were written.

CREATE TABLE runs (
  id            text PRIMARY KEY,
  status        text NOT NULL
                CHECK (status IN ('running', 'completed', 'aborted', 'interrupted', 'failed')),
  scenario_name text NOT NULL,
  camera        text NOT NULL CHECK (camera IN ('inboard', 'external')),
  operator      text NOT NULL CHECK (operator IN ('human', 'model')),
  participant   text,
  scenario_json text NOT NULL,
  summary_json  text,
  live_json     text,
  error         text,
  created_at    double precision NOT NULL,          -- [Unix ms]
  ended_at      double precision,                   -- [Unix ms]; NULL while running
  duration      double precision NOT NULL DEFAULT 0 -- simulated time stored [s]
);
CREATE INDEX runs_by_created ON runs (created_at DESC);
CREATE INDEX runs_by_status ON runs (status);

CREATE TABLE run_samples (
  run_id     text NOT NULL REFERENCES runs (id) ON DELETE CASCADE,
  chunk      bigint NOT NULL,
  first_tick bigint NOT NULL,
  count      bigint NOT NULL,
  data       bytea NOT NULL,
  PRIMARY KEY (run_id, chunk)
);

CREATE TABLE run_inputs (
  run_id   text NOT NULL REFERENCES runs (id) ON DELETE CASCADE,
  seq      bigint NOT NULL,
  t_client double precision NOT NULL,
  t_server double precision NOT NULL,
  t_sim    double precision NOT NULL,
  surge    double precision NOT NULL,
  sway     double precision NOT NULL,
  yaw      double precision NOT NULL,
  PRIMARY KEY (run_id, seq)
);
