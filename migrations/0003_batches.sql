-- 0003: batch runs (model-operator sweeps) and the job queue's per-job time limit.
-- A batch is one POST /api/batches: one `simulate` job per combination of its sweep, each storing
-- a model-operator run (runs.batch_id) and then queueing its identification (jobs.batch_id).
-- A batch's status and counts are derived from its jobs; the row keeps the request as given.

CREATE TABLE batches (
  id           INTEGER PRIMARY KEY AUTOINCREMENT,
  name         TEXT,                         -- optional label from the request
  request_json TEXT NOT NULL,                -- the request body, as accepted
  combinations INTEGER NOT NULL CHECK (combinations > 0),
  identify     INTEGER NOT NULL DEFAULT 1,   -- 0: the runs are not identified
  created_at   REAL NOT NULL,                -- [Unix ms]
  cancelled_at REAL                          -- POST /api/batches/{id}/cancel [Unix ms]
);

ALTER TABLE runs ADD COLUMN batch_id INTEGER REFERENCES batches (id);
CREATE INDEX runs_by_batch ON runs (batch_id) WHERE batch_id IS NOT NULL;

-- SQLite cannot alter a CHECK constraint: the jobs table is rebuilt (create the new one, copy,
-- drop, rename), keeping every row, its id and the AUTOINCREMENT counter. The trigger that
-- queues identifications names the table, so it is dropped first and created again after.
DROP TRIGGER runs_completed_identify;

CREATE TABLE jobs_v3 (
  id           INTEGER PRIMARY KEY AUTOINCREMENT,
  kind         TEXT NOT NULL CHECK (kind IN ('identify', 'simulate')),
  -- identify: the run to identify; simulate: the run it stored (NULL until it has)
  run_id       TEXT REFERENCES runs (id) ON DELETE CASCADE,
  batch_id     INTEGER REFERENCES batches (id) ON DELETE CASCADE,
  origin       TEXT NOT NULL CHECK (origin IN ('auto', 'api', 'batch')),
  options_json TEXT NOT NULL DEFAULT '{}',
  status       TEXT NOT NULL DEFAULT 'queued'
               CHECK (status IN ('queued', 'running', 'done', 'failed', 'cancelled')),
  attempts     INTEGER NOT NULL DEFAULT 0,
  max_attempts INTEGER NOT NULL DEFAULT 3,
  timeout_s    REAL CHECK (timeout_s IS NULL OR timeout_s > 0),  -- NULL: the kind's default
  progress     REAL NOT NULL DEFAULT 0,
  error        TEXT,
  result_json  TEXT,
  created_at   REAL NOT NULL,
  started_at   REAL,
  ended_at     REAL,
  CHECK (kind <> 'identify' OR run_id IS NOT NULL)
);
INSERT INTO jobs_v3 (id, kind, run_id, batch_id, origin, options_json, status, attempts, max_attempts,
                     timeout_s, progress, error, result_json, created_at, started_at, ended_at)
SELECT id, kind, run_id, NULL, origin, options_json, status, attempts, max_attempts,
       NULL, progress, error, result_json, created_at, started_at, ended_at
FROM jobs;
-- the counter of the old table (it may be past the largest id left, if jobs were deleted)
DELETE FROM sqlite_sequence WHERE name = 'jobs_v3';
UPDATE sqlite_sequence SET name = 'jobs_v3' WHERE name = 'jobs';
DROP TABLE jobs;
ALTER TABLE jobs_v3 RENAME TO jobs;
CREATE INDEX jobs_by_status ON jobs (status, id);
CREATE INDEX jobs_by_run ON jobs (run_id, id);
CREATE INDEX jobs_by_batch ON jobs (batch_id, id) WHERE batch_id IS NOT NULL;

-- as in 0002
CREATE TRIGGER runs_completed_identify
AFTER UPDATE OF status ON runs
WHEN NEW.status = 'completed' AND OLD.status <> 'completed' AND NEW.operator = 'human'
BEGIN
  INSERT INTO jobs (kind, run_id, origin, options_json, created_at)
  VALUES ('identify', NEW.id, 'auto', '{"method":"time"}',
          (julianday('now') - 2440587.5) * 86400000.0);
  INSERT INTO jobs (kind, run_id, origin, options_json, created_at)
  VALUES ('identify', NEW.id, 'auto', '{"method":"frequency"}',
          (julianday('now') - 2440587.5) * 86400000.0);
END;
