-- 0002: the durable job queue (identification of stored runs). A job goes
-- queued -> running -> done | failed | cancelled; workers claim the oldest queued job atomically
-- (one UPDATE ... RETURNING). A job left running by a crash goes back to queued at start-up.

CREATE TABLE jobs (
  id           INTEGER PRIMARY KEY AUTOINCREMENT,
  kind         TEXT NOT NULL CHECK (kind IN ('identify')),
  run_id       TEXT NOT NULL REFERENCES runs (id) ON DELETE CASCADE,
  origin       TEXT NOT NULL CHECK (origin IN ('auto', 'api')),  -- queued by the server or a user
  options_json TEXT NOT NULL DEFAULT '{}',  -- what to do (identify: method, window, modes, ...)
  status       TEXT NOT NULL DEFAULT 'queued'
               CHECK (status IN ('queued', 'running', 'done', 'failed', 'cancelled')),
  attempts     INTEGER NOT NULL DEFAULT 0,  -- claims so far
  max_attempts INTEGER NOT NULL DEFAULT 3,  -- a job failing this often is failed with its reason
  progress     REAL NOT NULL DEFAULT 0,     -- 0 .. 1
  error        TEXT,                        -- why the last attempt failed (clear text, no SQL)
  result_json  TEXT,                        -- the result (identify: ident_json) when done
  created_at   REAL NOT NULL,               -- [Unix ms]
  started_at   REAL,                        -- the last claim [Unix ms]
  ended_at     REAL                         -- done, failed or cancelled [Unix ms]
);
CREATE INDEX jobs_by_status ON jobs (status, id);
CREATE INDEX jobs_by_run ON jobs (run_id, id);

-- Every completed run with a person at the joystick is identified in the time and the
-- frequency domain without anyone asking: the jobs are queued in the same transaction that
-- stores the run's end, so a crash can never leave a completed run without its jobs.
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
