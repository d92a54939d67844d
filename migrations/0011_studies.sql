-- 0011: online studies (issue 15; docs/EXPERIMENTS.md "Online studies"). An experiment gains its
-- consent text's version and its study block (order, enrolment, prechecks, questionnaires,
-- validity, as normalised by the server); a participant gains where they came from (a personal
-- link or the public one, with the recruitment platform's id and parameters), their state, their
-- trial order (fixed when they join) and what their pre-checks measured. Consent records,
-- questionnaire answers, comprehension attempts and the validity of completed trial runs are
-- tables of their own, deleted with their participant (or run).
ALTER TABLE experiments ADD COLUMN consent_version TEXT NOT NULL DEFAULT '1';
ALTER TABLE experiments ADD COLUMN study_json TEXT NOT NULL DEFAULT '{}';
ALTER TABLE participants ADD COLUMN source TEXT NOT NULL DEFAULT 'personal'; -- 'personal' | 'public'
ALTER TABLE participants ADD COLUMN external_id TEXT;                        -- the id_param's value
ALTER TABLE participants ADD COLUMN params_json TEXT NOT NULL DEFAULT '{}';
ALTER TABLE participants ADD COLUMN state TEXT NOT NULL DEFAULT 'enrolled';
ALTER TABLE participants ADD COLUMN order_json TEXT NOT NULL DEFAULT '[]';   -- [] = protocol order
ALTER TABLE participants ADD COLUMN order_seed INTEGER;
ALTER TABLE participants ADD COLUMN latin_row INTEGER;
ALTER TABLE participants ADD COLUMN prechecks_json TEXT;
ALTER TABLE participants ADD COLUMN withdrawn_at REAL;
-- the same platform id joins an experiment once (a second enrolment is a rejoin)
CREATE UNIQUE INDEX participants_by_external ON participants (experiment_id, external_id)
  WHERE external_id IS NOT NULL;
CREATE TABLE consent_records (
  participant_id INTEGER PRIMARY KEY REFERENCES participants (id) ON DELETE CASCADE,
  at REAL NOT NULL, version TEXT NOT NULL, text_sha256 TEXT NOT NULL);
CREATE TABLE questionnaire_answers (
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  participant_id INTEGER NOT NULL REFERENCES participants (id) ON DELETE CASCADE,
  questionnaire TEXT NOT NULL, trial_index INTEGER,           -- NULL for before/after_trials
  answers_json TEXT NOT NULL, scores_json TEXT NOT NULL DEFAULT '{}', at REAL NOT NULL);
-- each questionnaire once per participant and trial: a second answer fails this constraint
CREATE UNIQUE INDEX questionnaire_answers_once
  ON questionnaire_answers (participant_id, questionnaire, COALESCE(trial_index, -1));
CREATE TABLE comprehension_attempts (
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  participant_id INTEGER NOT NULL REFERENCES participants (id) ON DELETE CASCADE,
  answer INTEGER NOT NULL, correct INTEGER NOT NULL, at REAL NOT NULL);
-- a completed trial run's validity, computed once when its trial status is first needed
CREATE TABLE trial_validity (
  run_id TEXT PRIMARY KEY REFERENCES runs (id) ON DELETE CASCADE,
  valid INTEGER NOT NULL, reason TEXT, sim_seconds REAL, input_activity REAL);
