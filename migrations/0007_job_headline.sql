-- 0007: each finished job keeps a headline, the few fields of its result a listing shows, written
-- with the result by the worker (io::identification_headline for an identification; the run's
-- summary for a simulation). The batch summary reads headlines, so no SQL of the server knows the
-- paths inside a result document. The results finished before this version get theirs here, from
-- the document shape they were written in (that of io/ident_json.cpp and jobs/simulate_job.cpp
-- at version 6); the headline is NULL for a job without a result.
ALTER TABLE jobs ADD COLUMN headline_json TEXT;
UPDATE jobs SET headline_json = json_object(
    'model', result_json ->> '$.models[0].label',
    'K_P', result_json -> '$.models[0].pid.K_P',
    'K_I', result_json -> '$.models[0].pid.K_I',
    'K_D', result_json -> '$.models[0].pid.K_D',
    'mse_identified', result_json -> '$.models[0].metrics.mse_identified')
  WHERE kind = 'identify' AND result_json IS NOT NULL AND json_valid(result_json);
UPDATE jobs SET headline_json = result_json -> '$.summary'
  WHERE kind = 'simulate' AND result_json IS NOT NULL AND json_valid(result_json);
