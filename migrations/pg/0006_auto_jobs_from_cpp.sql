-- 0006 (twin of ../0006_auto_jobs_from_cpp.sql): SQLite's version drops the trigger that
-- queued a person's identifications, now queued by Storage::finish_run in the run's ending
-- transaction. The PostgreSQL twin of 0002 never created it, so there is nothing to drop; the
-- number is kept so that both engines count versions alike.
DROP TRIGGER IF EXISTS runs_completed_identify ON runs;
