-- 0005: each stored joystick input records the control tick that applied it. Tick n samples the
-- held input at t = n h and steps from n h to (n + 1) h; an input superseded by a later one before
-- any tick sampled it, or one that came after the last tick, was never applied (NULL). Inputs
-- stored before this version have NULL too: their tick was not recorded.
ALTER TABLE run_inputs ADD COLUMN tick INTEGER CHECK (tick IS NULL OR tick >= 0);
