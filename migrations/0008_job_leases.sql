-- 0008: a running job's lease. A worker that claims a job holds it until lease_until and renews
-- the lease while it lives (a heartbeat of the worker process, and every progress report); a job
-- whose lease ran out (its worker was killed, its host lost) is taken back by any server's
-- sweeper: queued again while attempts are left, else failed, so it no longer waits for a restart
-- of the one process that ran it. Every write of an attempt names the attempt (jobs.attempts), so
-- a worker that comes back after its lease was taken cannot overwrite the newer attempt.
-- `worker` names the holder (host, process, thread) for an operator. Jobs left running by a
-- version without leases have none: the sweeper takes them back at once. No index on the lease:
-- the sweeper reads the few running jobs through jobs_by_status, and an index on a column every
-- progress report rewrites would add a page to each of those writes.
ALTER TABLE jobs ADD COLUMN lease_until REAL;  -- [Unix ms]; NULL unless running
ALTER TABLE jobs ADD COLUMN worker TEXT;       -- the holder of the last claim, e.g. host:1234/0
