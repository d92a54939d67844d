-- 0010 (twin of ../0010_job_wakeups.sql): idle job workers in other processes are woken when a
-- job becomes queued, by NOTIFY on the channel rovlab_jobs (storage::JobWakeups LISTENs on it):
-- a job queued through any server, a batch run's identification queued by the worker that
-- stored the run, an attempt that failed and waits for its retry, one taken back by the
-- sweeper. The notification is sent when the transaction commits; identical ones of one
-- transaction are sent once, so a batch of a thousand jobs is one wake-up.
CREATE FUNCTION rovlab_job_queued() RETURNS trigger LANGUAGE plpgsql AS $$
BEGIN
  PERFORM pg_notify('rovlab_jobs', '');
  RETURN NULL;
END
$$;
CREATE TRIGGER jobs_queued AFTER INSERT OR UPDATE OF status ON jobs
  FOR EACH ROW WHEN (NEW.status = 'queued') EXECUTE FUNCTION rovlab_job_queued();
