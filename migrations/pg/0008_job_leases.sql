-- 0008 (twin of ../0008_job_leases.sql): a running job's lease and its holder; the sweeper takes
-- back the jobs whose lease ran out, and every write of an attempt names the attempt.
ALTER TABLE jobs ADD COLUMN lease_until double precision;
ALTER TABLE jobs ADD COLUMN worker text;
-- the claims' subquery stays cheap on a long history: only queued rows are in it
CREATE INDEX jobs_queued ON jobs (id) WHERE status = 'queued';
