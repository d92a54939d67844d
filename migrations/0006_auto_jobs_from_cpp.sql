-- 0006: the automatic identification of a person's completed run is queued by the server's code
-- (app::automatic_identification, written by Storage::finish_run in the transaction that stores
-- the run's end), no longer by the trigger of 0002/0003: the rule is named where the rest of the
-- application's rules are, is unit-tested in-process, and moves to another database unchanged.
-- The guarantee is the same: the run's end and its jobs commit together or not at all.
DROP TRIGGER IF EXISTS runs_completed_identify;
