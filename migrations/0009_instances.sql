-- 0009: the server processes that share a database, and which of them records each live run.
-- Every `rovlab serve` registers itself at start-up (a key of its own, new at each start) and
-- beats every few seconds; a live run records the key of the server whose session records it.
-- A run left `running` by a server whose beat stopped (killed, its host lost) is turned
-- `interrupted`, with its data, by any other server (or by the next start), while the runs of
-- live servers are left alone. Runs stored before this version have no server: they are taken
-- as left behind.
CREATE TABLE instances (
  id           TEXT PRIMARY KEY,   -- the process's key, random, new at every start
  name         TEXT,               -- --instance NAME: the prefix of its session ids (a proxy's rule)
  public_url   TEXT,               -- --public-url: where its WebSockets are reached
  started_at   REAL NOT NULL,      -- [Unix ms]
  heartbeat_at REAL NOT NULL       -- [Unix ms] its last beat
);
ALTER TABLE runs ADD COLUMN instance TEXT;  -- the key of the server recording a live run
