-- 0007 (twin of ../0007_job_headline.sql): each finished job keeps a headline, the few fields
-- of its result a listing shows. Results written before this version get theirs from the
-- document shape of version 6, as in SQLite's version.
ALTER TABLE jobs ADD COLUMN headline_json text;
UPDATE jobs SET headline_json = jsonb_build_object(
    'model', result_json::jsonb #>> '{models,0,label}',
    'K_P', result_json::jsonb #> '{models,0,pid,K_P}',
    'K_I', result_json::jsonb #> '{models,0,pid,K_I}',
    'K_D', result_json::jsonb #> '{models,0,pid,K_D}',
    'mse_identified', result_json::jsonb #> '{models,0,metrics,mse_identified}')::text
  WHERE kind = 'identify' AND result_json IS NOT NULL;
UPDATE jobs SET headline_json = (result_json::jsonb -> 'summary')::text
  WHERE kind = 'simulate' AND result_json IS NOT NULL;
