-- 0010: nothing for SQLite. Its PostgreSQL twin (pg/0010_job_wakeups.sql) adds the trigger whose
-- NOTIFY wakes job workers in other processes; an SQLite file has one server and its workers
-- are its threads, woken directly. The version is kept so that both engines count alike.
SELECT 1;
