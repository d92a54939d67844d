-- 0005 (twin of ../0005_input_tick.sql): each stored input records the control tick that
-- applied it (NULL: never applied, or stored before this version).
ALTER TABLE run_inputs ADD COLUMN tick bigint CHECK (tick IS NULL OR tick >= 0);
