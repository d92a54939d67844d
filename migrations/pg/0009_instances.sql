-- 0009 (twin of ../0009_instances.sql): the server processes sharing the database, their
-- heartbeats, and which of them records each live run.
CREATE TABLE instances (
  id           text PRIMARY KEY,
  name         text,
  public_url   text,
  started_at   double precision NOT NULL,
  heartbeat_at double precision NOT NULL
);
ALTER TABLE runs ADD COLUMN instance text;
CREATE INDEX runs_running ON runs (instance) WHERE status = 'running';
