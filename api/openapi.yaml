openapi: 3.0.3
info:
  title: rovlab
  version: "1"
  description: >
    REST API of rovlab (see PROTOCOL.md for the WebSocket of a live session, ws/*.schema.json for
    its messages). Times on the wall clock are Unix milliseconds (JSON numbers); simulated times
    are seconds. Every error is an Error document with a stable code. A JSON body may nest objects
    and arrays at most 64 levels deep (400 invalid_json naming the limit). Any request may be
    answered 503 too_many_connections (--max-connections open and none idle) or server_busy (out of
    file descriptors) at accept, before it is read, with Retry-After 1 and the connection closed.
paths:
  /api/health:
    get:
      summary: The server is up
      responses:
        "200":
          description: ok
          content:
            application/json:
              schema:
                type: object
                required: [status, version, sessions, database]
                properties:
                  status: {type: string, enum: [ok, degraded], description: "degraded while the database's last write failed"}
                  version: {type: string}
                  sessions: {type: integer, description: live sessions now}
                  database:
                    type: object
                    description: "the writes' health; while not ok, each health request tries a small write first"
                    required: [status, failed_writes, consecutive_failures, last_failure, last_failure_at]
                    properties:
                      status: {type: string, enum: [ok, failing, read_only]}
                      failed_writes: {type: integer, description: writes that failed since the start}
                      consecutive_failures: {type: integer, description: since the last write that succeeded}
                      last_failure: {type: string, nullable: true, enum: [full, io, corrupt, read_only, busy, other, null]}
                      last_failure_at: {type: number, nullable: true, description: "[Unix ms]"}
  /api/openapi.yaml:
    get:
      summary: This document
      responses:
        "200": {description: the OpenAPI document, content: {application/yaml: {}}}
  /api/run.schema.json:
    get:
      summary: JSON Schema of a run document
      responses:
        "200": {description: the schema, content: {application/json: {}}}
  /api/ws/{message}.schema.json:
    get:
      summary: JSON Schema of one WebSocket message (start, input, frame_ack, stop, ping, hello, frame, status, end, pong, error)
      parameters:
        - {name: message, in: path, required: true, schema: {type: string}}
      responses:
        "200": {description: the schema, content: {application/json: {}}}
        "404": {$ref: "#/components/responses/NotFound"}
  /api/vehicles:
    get:
      summary: Vehicle presets
      responses:
        "200":
          description: the list
          content:
            application/json:
              schema:
                type: object
                required: [vehicles]
                properties:
                  vehicles:
                    type: array
                    items: {type: object, required: [name, description], properties: {name: {type: string}, description: {type: string}}}
  /api/vehicles/{name}:
    get:
      summary: One vehicle document
      parameters:
        - {name: name, in: path, required: true, schema: {type: string}}
      responses:
        "200": {description: the vehicle document, content: {application/json: {schema: {type: object}}}}
        "404": {$ref: "#/components/responses/NotFound"}
  /api/scenarios:
    get:
      summary: Scenario presets
      responses:
        "200":
          description: the list
          content:
            application/json:
              schema:
                type: object
                required: [scenarios]
                properties:
                  scenarios:
                    type: array
                    items:
                      type: object
                      required: [name, description, camera, mission, duration]
                      properties:
                        name: {type: string}
                        description: {type: string}
                        camera: {type: string, enum: [inboard, external]}
                        mission: {type: string, enum: [marks, random, multisine, open_loop]}
                        duration: {type: number}
  /api/scenarios/{name}:
    get:
      summary: One scenario document
      parameters:
        - {name: name, in: path, required: true, schema: {type: string}}
      responses:
        "200": {description: the scenario document, content: {application/json: {schema: {type: object}}}}
        "404": {$ref: "#/components/responses/NotFound"}
  /api/sessions:
    post:
      summary: Create a live session from a scenario
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              additionalProperties: false
              properties:
                scenario:
                  description: a preset name, or a scenario document (default the catalog's default preset)
                  oneOf: [{type: string}, {type: object}]
                camera: {type: string, enum: [inboard, external], description: overrides the scenario's camera}
                participant: {type: string, pattern: "^[A-Za-z0-9._-]{1,64}$", description: "labels the run; needs the admin key (403 forbidden, field /participant, otherwise)"}
                time_scale:
                  type: number
                  minimum: 1
                  maximum: 20
                  description: >-
                    admin key only (else 403 forbidden, field /time_scale): the session clock runs
                    at k x real time (simulated seconds per wall second) for scripted operators;
                    ticks, frames and the video delay follow it, every delay stays in simulated
                    time, and the run records it in live.time_scale. Default 1; never for a
                    participant's trial session.
      responses:
        "201":
          description: created, state ready; connect to ws_url within the idle timeout
          content:
            application/json:
              schema:
                type: object
                required: [id, token, ws_url, state, scenario]
                properties:
                  id: {type: string}
                  token: {type: string, description: 64 hex digits; present it on the WebSocket and to DELETE}
                  ws_url: {type: string, example: "/ws/sessions/3f2a9c1d0b4e5f6a?token=...", description: "a path on the host the client used; absolute (<public URL>/ws/sessions/...) when the server runs with --public-url (docs/SCALING.md)"}
                  state: {type: string, enum: [ready]}
                  time_scale: {type: number, description: "simulated seconds per wall second (1: real time)"}
                  scenario: {type: object, description: "the session's view of its scenario, as in hello (ws/hello.schema.json)"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "403": {description: "forbidden (field /participant or /time_scale): a participant code or a time_scale without the admin key", content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}}
        "413": {$ref: "#/components/responses/TooLarge"}
        "503": {$ref: "#/components/responses/Unavailable"}
    get:
      summary: Live sessions
      responses:
        "200":
          description: the list (never the tokens)
          content:
            application/json:
              schema:
                type: object
                required: [sessions]
                properties:
                  sessions: {type: array, items: {$ref: "#/components/schemas/Session"}}
  /api/sessions/{id}:
    parameters:
      - {name: id, in: path, required: true, schema: {type: string}}
    get:
      summary: One live session
      responses:
        "200": {description: the session, content: {application/json: {schema: {$ref: "#/components/schemas/Session"}}}}
        "404": {$ref: "#/components/responses/NotFound"}
    delete:
      summary: Abort a live session; the partial run is stored with status aborted
      parameters:
        - {name: Authorization, in: header, required: true, schema: {type: string, example: "Bearer <token>"}}
      responses:
        "200":
          description: aborted and stored (run_id null if it had not started)
          content:
            application/json:
              schema:
                type: object
                required: [id, run_id, status]
                properties:
                  id: {type: string}
                  run_id: {type: string, nullable: true}
                  status: {type: string, description: "aborted (or how it had already ended)"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "421": {description: "other_server: another server on the database holds the session; send the DELETE to it", content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}}
  /api/runs:
    description: >-
      The runs need a credential, `Authorization: Bearer <credential>` (when the server has an
      admin key): the list takes only the admin key; one run (and its samples.csv, inputs) also
      the access code of the participant who ran it or the token of the live session that
      recorded it. 401 unauthorized without a credential, 403 forbidden with one that does not
      reach the run.
    get:
      security: [{adminKey: []}]
      summary: Stored runs, newest first
      parameters:
        - {name: limit, in: query, schema: {type: integer, minimum: 1, maximum: 1000, default: 50}}
        - {name: offset, in: query, schema: {type: integer, minimum: 0, default: 0}}
        - {name: status, in: query, schema: {type: string, enum: [running, completed, aborted, interrupted, failed]}}
        - {name: camera, in: query, schema: {type: string, enum: [inboard, external]}}
        - {name: scenario, in: query, schema: {type: string}}
        - {name: experiment, in: query, description: "an experiment's id: the runs of its trials", schema: {type: string}}
        - {name: participant, in: query, description: "a participant's code", schema: {type: string}}
      responses:
        "200":
          description: a page of runs and the total matching
          content:
            application/json:
              schema:
                type: object
                required: [runs, total]
                properties:
                  runs: {type: array, items: {$ref: "#/components/schemas/RunHeader"}}
                  total: {type: integer}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
  /api/runs/{id}:
    get:
      security: [{adminKey: []}, {accessCode: []}, {sessionToken: []}]
      summary: The run document with all samples and inputs
      parameters:
        - {name: id, in: path, required: true, schema: {type: string}}
      responses:
        "200":
          description: >-
            run.schema.json, plus `identification`: one entry per identification job of the run
            (a completed human run gets a "time" and a "frequency" job automatically)
          content:
            application/json:
              schema:
                type: object
                properties:
                  identification: {type: array, items: {$ref: "#/components/schemas/IdentificationEntry"}}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
    delete:
      security: [{adminKey: []}]
      summary: "Delete a run: its samples, inputs, identification jobs and validity, audited (docs/EXPERIMENTS.md, Data rights and export)"
      description: >-
        One transaction with its audit entry (GET /api/audit). A run still running (its live
        session holds it) is 409 run_live. The body is empty (or {}).
      parameters:
        - {name: id, in: path, required: true, schema: {type: string}}
      responses:
        "200":
          description: "what was removed, and the audit entry written in the same transaction"
          content: {application/json: {schema: {$ref: "#/components/schemas/Deletion"}}}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {description: "run_live: a run it would remove is still running (nothing was removed)", content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}}
  /api/runs/{id}/samples.csv:
    get:
      security: [{adminKey: []}, {accessCode: []}, {sessionToken: []}]
      summary: The samples as CSV (header row; columns as `rovlab simulate --out x.csv`)
      parameters:
        - {name: id, in: path, required: true, schema: {type: string}}
      responses:
        "200": {description: CSV, content: {text/csv: {}}}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
  /api/runs/{id}/inputs:
    get:
      security: [{adminKey: []}, {accessCode: []}, {sessionToken: []}]
      summary: Every joystick input received
      parameters:
        - {name: id, in: path, required: true, schema: {type: string}}
      responses:
        "200":
          description: the inputs in seq order
          content:
            application/json:
              schema:
                type: object
                required: [inputs]
                properties:
                  inputs:
                    type: array
                    items:
                      type: object
                      required: [seq, t_client, t_server, t_sim, tick, axes]
                      properties:
                        seq: {type: integer}
                        t_client: {type: number}
                        t_server: {type: number}
                        t_sim: {type: number}
                        tick: {type: integer, nullable: true, minimum: 0, description: "the control tick n that applied the input (sampled at n h); null when superseded before any tick or after the last"}
                        axes: {type: array, items: {type: number}, minItems: 3, maxItems: 3}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
  /api/jobs:
    description: >-
      Every /api/jobs operation needs the admin key, `Authorization: Bearer <key>` (401
      unauthorized without it, 403 forbidden with another): generated at the server's first
      start, printed once and kept in DATA_DIR/admin_key, or set by --admin-key / ROVLAB_ADMIN_KEY.
    post:
      security: [{adminKey: []}]
      summary: Queue an identification of a stored run (ended; any operator)
      description: >-
        The options are those of `rovlab identify`. Unknown fields, wrong types and values out of
        range are refused with 400 invalid_option naming the field; a window that does not fit in
        the run is refused. A job that throws is retried up to max_attempts (3); bad input (the
        identification refuses the run) fails at once with the reason in `error`.
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              required: [run_id]
              additionalProperties: false
              properties:
                run_id: {type: string}
                method: {type: string, enum: [time, frequency, both], default: both}
                window: {type: number, minimum: 0, exclusiveMinimum: true, description: "identified length [s]; default min(250, the run after window_start)"}
                window_start: {type: number, minimum: 0, default: 0}
                modes:
                  oneOf:
                    - {type: array, items: {type: string, enum: [x, y, psi]}, minItems: 1}
                    - {type: string, description: "comma-separated, e.g. \"x,psi\""}
                estimate_delays: {type: boolean, description: "fit the reaction delay T_dh (T^ tied to T_d + T_dh) in both domains; default: true for a run with a person at the joystick, false (the model operator's own delays) for a model run"}
                structure: {type: string, enum: [pid, pid+lag1, pid+lag2, auto], description: "the time-domain operator structure: the paper's PID, with a first- or second-order neuromuscular lag, or auto (the PID headline and all three compared by VAF, BIC and residual whiteness); default: auto for a person's run on the linear plant, pid otherwise"}
                estimate_feedforward_gain: {type: boolean, description: "fit the feed-forward share g in [0, 1] too; default: true for a run with a person at the joystick, false (the model operator's own g) for a model run"}
                plant: {type: string, enum: [linear, nonlinear], default: linear}
                timeout_s:
                  type: number
                  minimum: 0.01
                  maximum: 86400
                  default: 600
                  description: >-
                    the job's time limit per attempt [s]: an attempt past it is abandoned (at its next
                    progress report; an identification's fit has none, so at the fit's end), counted
                    failed with the error "timed out after N s" and retried up to max_attempts
            example: {run_id: "r-123", method: both, window: 100, modes: [x, y, psi], estimate_delays: false, plant: linear, timeout_s: 120}
      responses:
        "201": {description: the job as queued (result null), content: {application/json: {schema: {$ref: "#/components/schemas/Job"}}}}
        "400": {$ref: "#/components/responses/BadRequest"}
        "404": {description: "unknown_run (field /run_id)", content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}}
        "409": {description: "run_not_ended: the run is still live", content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
    get:
      security: [{adminKey: []}]
      summary: Jobs, newest first (without their results)
      parameters:
        - {name: limit, in: query, schema: {type: integer, minimum: 1, maximum: 1000, default: 50}}
        - {name: offset, in: query, schema: {type: integer, minimum: 0, default: 0}}
        - {name: status, in: query, schema: {type: string, enum: [queued, running, done, failed, cancelled]}}
        - {name: run_id, in: query, schema: {type: string}}
        - {name: batch, in: query, description: "the jobs of one batch", schema: {type: integer, minimum: 1}}
      responses:
        "200":
          description: a page of jobs and the total matching
          content:
            application/json:
              schema:
                type: object
                required: [jobs, total, limit, offset]
                properties:
                  jobs: {type: array, items: {$ref: "#/components/schemas/Job"}}
                  total: {type: integer}
                  limit: {type: integer}
                  offset: {type: integer}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
  /api/jobs/{id}:
    parameters:
      - {name: id, in: path, required: true, schema: {type: integer, minimum: 1}}
    get:
      security: [{adminKey: []}]
      summary: One job with its result (the ident_json document of `rovlab identify --out`) when done
      responses:
        "200": {description: the job, content: {application/json: {schema: {$ref: "#/components/schemas/Job"}}}}
        "404": {$ref: "#/components/responses/NotFound"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
    delete:
      security: [{adminKey: []}]
      summary: Cancel a queued or running job (a running identification's result is discarded)
      responses:
        "200": {description: "the job, now cancelled (without result)", content: {application/json: {schema: {$ref: "#/components/schemas/Job"}}}}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {description: "job_ended: done, failed or cancelled already", content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
  /api/experiments:
    description: >-
      Experiments (docs/EXPERIMENTS.md): a named protocol of 1 to 50 trials that participants run
      in order with their own access code. Every /api/experiments operation needs the admin key
      (401 unauthorized without it, 403 forbidden with another credential, a participant's too).
    post:
      security: [{adminKey: []}]
      summary: Create an experiment; its trials' scenarios are resolved and kept as they are now
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              required: [name, instructions, trials]
              additionalProperties: false
              properties:
                name: {type: string, minLength: 1, maxLength: 200}
                instructions: {type: string, maxLength: 20000, description: "shown to the participant before the first trial"}
                consent: {type: string, maxLength: 20000, default: "", description: "the consent text the participant's page asks to accept"}
                consent_version: {type: string, minLength: 1, maxLength: 64, default: "1", description: "the consent text's version, recorded with each participant's consent"}
                study:
                  allOf:
                    - {$ref: "#/components/schemas/StudyRequest"}
                  nullable: true
                break_seconds: {type: number, minimum: 0, maximum: 600, default: 30, description: "the pause offered between trials [s]"}
                trials:
                  type: array
                  minItems: 1
                  maxItems: 50
                  items:
                    type: object
                    required: [scenario]
                    additionalProperties: false
                    properties:
                      scenario:
                        oneOf:
                          - {type: string, description: a scenario preset name}
                          - {type: object, description: "a scenario document (scenario.schema.json)"}
                      camera: {type: string, enum: [inboard, external], description: "overrides the scenario's"}
                      label: {type: string, maxLength: 100}
                      duration: {type: number, minimum: 0, exclusiveMinimum: true, maximum: 3600, description: "overrides the scenario's [s]"}
                      practice: {type: boolean, default: false, description: "a practice trial: first in every order, its run not identified and not in the report"}
            example:
              name: cameras
              instructions: Follow the marks as closely as you can.
              break_seconds: 30
              trials:
                - {scenario: paper_marks_inboard, label: inboard}
                - {scenario: paper_marks_external, label: external}
      responses:
        "201": {description: the experiment, content: {application/json: {schema: {$ref: "#/components/schemas/Experiment"}}}}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
    get:
      security: [{adminKey: []}]
      summary: Experiments, newest first
      parameters:
        - {name: limit, in: query, schema: {type: integer, minimum: 1, maximum: 1000, default: 50}}
        - {name: offset, in: query, schema: {type: integer, minimum: 0, default: 0}}
      responses:
        "200":
          description: a page of experiments and the total
          content:
            application/json:
              schema:
                type: object
                required: [experiments, total]
                properties:
                  experiments: {type: array, items: {$ref: "#/components/schemas/Experiment"}}
                  total: {type: integer}
                  limit: {type: integer}
                  offset: {type: integer}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
  /api/experiments/{id}:
    parameters:
      - {name: id, in: path, required: true, schema: {type: string}}
    get:
      security: [{adminKey: []}]
      summary: One experiment
      responses:
        "200": {description: the experiment, content: {application/json: {schema: {$ref: "#/components/schemas/Experiment"}}}}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
    delete:
      security: [{adminKey: []}]
      summary: "Delete an experiment: its participants and everything of theirs, every run of its trials, audited"
      description: >-
        One transaction with its audit entry. A live run of the experiment is 409 run_live; a
        session opened but not started is aborted first. Free runs are never touched. The body
        is empty (or {}).
      responses:
        "200":
          description: "what was removed, and the audit entry written in the same transaction"
          content: {application/json: {schema: {$ref: "#/components/schemas/Deletion"}}}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {description: "run_live: a run it would remove is still running (nothing was removed)", content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}}
  /api/experiments/{id}/participants:
    parameters:
      - {name: id, in: path, required: true, schema: {type: string}}
    post:
      security: [{adminKey: []}]
      summary: Add a participant; the answer carries their access code and link (lists never show them)
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              required: [code]
              additionalProperties: false
              properties:
                code: {type: string, pattern: "^[A-Za-z0-9_-]{1,32}$", description: "the experimenter's name for them"}
            example: {code: P01}
      responses:
        "201":
          description: the participant with their credential
          content:
            application/json:
              schema:
                type: object
                required: [code, access_code, link]
                properties:
                  code: {type: string}
                  access_code: {type: string, description: "256 bits from the kernel's CSPRNG, hex: the participant's credential (Bearer)"}
                  link: {type: string, example: "/experiment.html?access=<access_code>"}
                  created_at: {type: number}
                  source: {type: string, enum: [personal]}
                  order: {type: array, items: {type: integer}, description: "protocol indices in this participant's order (the study's rule)"}
                  order_seed: {type: integer, nullable: true}
                  latin_row: {type: integer, nullable: true}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {description: "duplicate_participant: the code is taken in this experiment (field /code)", content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}}
    get:
      security: [{adminKey: []}]
      summary: The participants and their trials' status (no access codes)
      responses:
        "200":
          description: in the order they joined
          content:
            application/json:
              schema:
                type: object
                required: [participants]
                properties:
                  participants:
                    type: array
                    items: {$ref: "#/components/schemas/ParticipantSummary"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
  /api/experiments/{id}/participants/{code}:
    parameters:
      - {name: id, in: path, required: true, schema: {type: string}}
      - {name: code, in: path, required: true, schema: {type: string}}
    get:
      security: [{adminKey: []}]
      summary: "One participant with their access code and link (to hand a lost link out again) and their trials' status"
      responses:
        "200":
          description: the participant
          content:
            application/json:
              schema:
                allOf:
                  - {$ref: "#/components/schemas/ParticipantSummary"}
                  - type: object
                    properties:
                      access_code: {type: string, description: "absent for a withdrawn participant"}
                      link: {type: string}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
    delete:
      security: [{adminKey: []}]
      summary: "Delete a participant: their runs (samples, inputs, jobs, validity), consent, answers, comprehension attempts and their row, audited"
      description: >-
        One transaction with its audit entry; never another participant's rows, never a free run
        that carries the same code. A live run of theirs is 409 run_live; a session of theirs
        opened but not started is aborted first. Unlike a withdrawal no tombstone is kept: a
        public participant's external id may enrol again. A participant who withdrew is 409
        conflict: their data are gone, and their tombstone (which keeps their id from enrolling
        again) stays. The body is empty (or {}).
      responses:
        "200":
          description: "what was removed, and the audit entry written in the same transaction"
          content: {application/json: {schema: {$ref: "#/components/schemas/Deletion"}}}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {description: "run_live: a run it would remove is still running (nothing was removed)", content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}}
  /api/experiments/{id}/study:
    parameters:
      - {name: id, in: path, required: true, schema: {type: string}}
    patch:
      security: [{adminKey: []}]
      summary: Open or close a study's public enrolment, or change its quota
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              additionalProperties: false
              properties:
                open: {type: boolean}
                quota: {type: integer, minimum: 1, maximum: 100000, nullable: true, description: "null: no quota"}
            example: {open: false}
      responses:
        "200": {description: the experiment, content: {application/json: {schema: {$ref: "#/components/schemas/Experiment"}}}}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {description: "conflict: the experiment has no enrolment", content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}}
  /api/experiments/{id}/monitor:
    parameters:
      - {name: id, in: path, required: true, schema: {type: string}}
    get:
      security: [{adminKey: []}]
      summary: "The study's progress now: participants by state, and per trial started, completed, invalid, aborted and dropped out"
      responses:
        "200":
          description: >-
            dropped_out counts the participants not completed, not running, whose last started
            trial is this one and who did nothing for 10 minutes
          content:
            application/json:
              schema:
                type: object
                required: [counts, trials, participants, at]
                properties:
                  counts:
                    type: object
                    properties:
                      enrolled: {type: integer}
                      screened_out: {type: integer}
                      consented: {type: integer}
                      in_progress: {type: integer}
                      completed: {type: integer}
                      withdrawn: {type: integer}
                  trials:
                    type: array
                    items:
                      type: object
                      properties:
                        index: {type: integer}
                        label: {type: string}
                        practice: {type: boolean}
                        started: {type: integer}
                        completed: {type: integer}
                        invalid: {type: integer}
                        aborted: {type: integer}
                        dropped_out: {type: integer}
                  participants:
                    type: array
                    items:
                      type: object
                      properties:
                        code: {type: string}
                        source: {type: string, enum: [personal, public]}
                        state: {$ref: "#/components/schemas/ParticipantState"}
                        position: {type: integer, nullable: true, description: "the place of their next trial in their order"}
                        last_activity: {type: number, nullable: true, description: "[Unix ms]"}
                  at: {type: number}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
  /api/studies/{id}:
    parameters:
      - {name: id, in: path, required: true, schema: {type: string}}
    get:
      security: []
      summary: "A study's public face for its landing page (no credential)"
      responses:
        "200":
          description: the study
          content:
            application/json:
              schema:
                type: object
                required: [id, name, open, full, id_param, extra_params, prechecks, consent_version]
                properties:
                  id: {type: string}
                  name: {type: string}
                  open: {type: boolean}
                  full: {type: boolean, description: "its quota of public participants is reached"}
                  id_param: {type: string}
                  extra_params: {type: array, items: {type: string}}
                  prechecks: {$ref: "#/components/schemas/Prechecks"}
                  consent_version: {type: string}
        "404": {$ref: "#/components/responses/NotFound"}
  /api/studies/{id}/enrol:
    parameters:
      - {name: id, in: path, required: true, schema: {type: string}}
    post:
      security: []
      summary: "Enrol by the public link: the platform's id makes the participant (the same id again rejoins)"
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              required: [params]
              additionalProperties: false
              properties:
                params: {type: object, additionalProperties: {type: string}, description: "the URL's parameters: the id_param (1..128 of [A-Za-z0-9_.-]) and the extra_params (strings of at most 256 bytes) are kept, others ignored"}
            example: {params: {PROLIFIC_PID: 5f0a1b, STUDY_ID: st1, SESSION_ID: se1}}
      responses:
        "201": {description: a new participant, content: {application/json: {schema: {$ref: "#/components/schemas/Enrolment"}}}}
        "200": {description: "the same participant again (rejoined: true, the same access code)", content: {application/json: {schema: {$ref: "#/components/schemas/Enrolment"}}}}
        "400": {$ref: "#/components/responses/BadRequest"}
        "403": {description: "forbidden: this id withdrew and may not take part again", content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {description: "enrolment_closed or quota_full (new ids only)", content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}}
  /api/experiments/{id}/report:
    parameters:
      - {name: id, in: path, required: true, schema: {type: string}}
    get:
      security: [{adminKey: []}]
      summary: "The paper's Tables 1-3 per participant and over participants, and the manual-control parameters of runs with forcing functions (docs/EXPERIMENTS.md)"
      parameters:
        - {name: format, in: query, schema: {type: string, enum: [json, csv], default: json}}
      responses:
        "200":
          description: >-
            JSON: the report; CSV (format=csv): one value a line, columns table (table1, table2,
            table3, manual_control), participant ("overall" for the overall rows), camera, domain,
            mode, quantity, value, sd, ci95_lo, ci95_hi, unit, runs, participants
          content:
            application/json: {schema: {$ref: "#/components/schemas/Report"}}
            text/csv: {}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
  /api/participant:
    get:
      security: [{accessCode: []}]
      summary: "The participant of the access code: their experiment, trials and the next trial"
      responses:
        "200":
          description: next is null once every trial is completed
          content:
            application/json:
              schema:
                type: object
                required: [code, experiment, trials, next, state, order, questionnaires, pending_questionnaire]
                properties:
                  code: {type: string}
                  source: {type: string, enum: [personal, public]}
                  external_id: {type: string, nullable: true}
                  params: {type: object, additionalProperties: {type: string}}
                  state: {$ref: "#/components/schemas/ParticipantState"}
                  order: {type: array, items: {type: integer}}
                  order_seed: {type: integer, nullable: true}
                  latin_row: {type: integer, nullable: true}
                  consent: {$ref: "#/components/schemas/Consent"}
                  prechecks: {type: object, nullable: true, description: "what the page posted, with the server's judgement (passed, reasons)"}
                  experiment:
                    type: object
                    required: [id, name, instructions, consent, break_seconds]
                    properties:
                      id: {type: string}
                      name: {type: string}
                      instructions: {type: string}
                      consent: {type: string}
                      consent_version: {type: string}
                      consent_sha256: {type: string, description: "hex SHA-256 of the consent text (UTF-8)"}
                      break_seconds: {type: number}
                      study: {$ref: "#/components/schemas/Study"}
                  trials:
                    type: array
                    items:
                      allOf:
                        - {$ref: "#/components/schemas/Trial"}
                        - {$ref: "#/components/schemas/TrialStatus"}
                  next: {type: integer, nullable: true, description: "the first trial in order not valid-completed"}
                  questionnaires:
                    type: array
                    items:
                      type: object
                      properties:
                        id: {type: string}
                        when: {$ref: "#/components/schemas/QuestionnaireWhen"}
                        trial_index: {type: integer, nullable: true}
                        answered: {type: boolean}
                  pending_questionnaire:
                    type: object
                    nullable: true
                    description: "the questionnaire due now, with its items"
                    properties:
                      id: {type: string}
                      when: {$ref: "#/components/schemas/QuestionnaireWhen"}
                      trial_index: {type: integer, nullable: true}
                      kind: {type: string, enum: [nasa_tlx, demographics, custom]}
                      title: {type: string, nullable: true}
                      items: {type: array, items: {$ref: "#/components/schemas/Item"}}
                  comprehension_passed: {type: boolean, nullable: true}
                  completion:
                    type: object
                    nullable: true
                    properties:
                      url: {type: string, nullable: true}
                      code: {type: string, nullable: true}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
  /api/participant/trials/{index}/session:
    parameters:
      - {name: index, in: path, required: true, schema: {type: integer, minimum: 0}}
    post:
      security: [{accessCode: []}]
      summary: A live session of the participant's next trial (its run records the participant, experiment and trial)
      description: >-
        Only the `next` trial: an aborted, interrupted, failed or invalid trial stays next and may
        be run again; any other index is 409 trial_out_of_order, a trial being run in another
        session 409 trial_running. With a study, 409 consent_required, questionnaire_pending or
        comprehension_required (before the first real trial). A practice trial's run gets no
        identification jobs. The body is empty (or {}). Driving the session is as for POST /api/sessions.
      responses:
        "201": {description: "as POST /api/sessions: id, token, ws_url, state, scenario", content: {application/json: {schema: {$ref: "#/paths/~1api~1sessions/post/responses/201/content/application~1json/schema"}}}}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {description: "trial_out_of_order, trial_running, consent_required, questionnaire_pending or comprehension_required", content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}}
        "503": {$ref: "#/components/responses/Unavailable"}
  /api/participant/ping:
    get:
      security: [{accessCode: []}]
      summary: "The server's clock: a tiny answer for the pre-checks' round trip"
      responses:
        "200": {description: the time, content: {application/json: {schema: {type: object, required: [t], properties: {t: {type: number, description: "[Unix ms]"}}}}}}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
  /api/participant/prechecks:
    post:
      security: [{accessCode: []}]
      summary: "What the page measured before consent; the server judges it against the study's thresholds"
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              required: [checks]
              additionalProperties: false
              properties:
                passed: {type: boolean, description: "the page's own judgement (recorded; the server's decides)"}
                checks:
                  type: object
                  description: "each {ok, value}: webgl.value bool, fps.value number, screen.value {w, h}, input.value [gamepad|keyboard|pointer], rtt_ms.value number (median of 5 pings)"
                  additionalProperties: {type: object}
                user_agent: {type: string, maxLength: 1000}
      responses:
        "200":
          description: "passed, or screened_out with the screened-out redirect and code"
          content:
            application/json:
              schema:
                type: object
                required: [state, passed, reasons, redirect, code]
                properties:
                  state: {$ref: "#/components/schemas/ParticipantState"}
                  passed: {type: boolean}
                  reasons: {type: array, items: {type: string, enum: [webgl, fps, screen, input, rtt, webgl_missing, fps_missing, screen_missing, input_missing, rtt_missing]}}
                  redirect: {type: string, nullable: true}
                  code: {type: string, nullable: true}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "409": {description: "conflict: a trial has started already", content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}}
  /api/participant/consent:
    post:
      security: [{accessCode: []}]
      summary: "The participant's consent, recorded with the time and the consent text's version and hash"
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              required: [version, text_sha256]
              additionalProperties: false
              properties:
                version: {type: string}
                text_sha256: {type: string, description: "hex SHA-256 of the consent text as UTF-8"}
      responses:
        "201": {description: the consent record, content: {application/json: {schema: {$ref: "#/components/schemas/Consent"}}}}
        "200": {description: "the record given before (a reload does not ask again)", content: {application/json: {schema: {$ref: "#/components/schemas/Consent"}}}}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "409": {description: "consent_changed: the version or the hash is not the experiment's (field /version or /text_sha256): reload", content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}}
  /api/participant/comprehension:
    post:
      security: [{accessCode: []}]
      summary: "An answer to the comprehension question (every attempt recorded)"
      requestBody:
        required: true
        content:
          application/json:
            schema: {type: object, required: [answer], additionalProperties: false, properties: {answer: {type: integer, minimum: 0}}}
      responses:
        "200": {description: whether it was right and how many attempts so far, content: {application/json: {schema: {type: object, required: [correct, attempts], properties: {correct: {type: boolean}, attempts: {type: integer}}}}}}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {description: "consent_required", content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}}
  /api/participant/questionnaires/{qid}:
    parameters:
      - {name: qid, in: path, required: true, schema: {type: string}}
    post:
      security: [{accessCode: []}]
      summary: "A questionnaire answered (once per questionnaire and trial)"
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              required: [answers]
              additionalProperties: false
              properties:
                trial_index: {type: integer, nullable: true, description: "the trial it follows (after_each_trial, after_trial); null for before_trials and after_trials"}
                answers: {type: object, description: "{item id: value}: likert an integer 1..points, slider a number on its grid, choice one of its strings, text a string, pairs an array of the chosen ids"}
            example: {trial_index: 1, answers: {mental: 40, physical: 20, temporal: 50, performance: 30, effort: 55, frustration: 10}}
      responses:
        "201":
          description: the answer and its scores
          content:
            application/json:
              schema:
                type: object
                required: [id, questionnaire, trial_index, answers, scores, at]
                properties:
                  id: {type: integer}
                  questionnaire: {type: string}
                  trial_index: {type: integer, nullable: true}
                  answers: {type: object}
                  scores: {type: object, description: "NASA-TLX: raw_tlx (the mean of the six) and, with weights, weighted_tlx (sum of w_i r_i / 15); {} otherwise", properties: {raw_tlx: {type: number}, weighted_tlx: {type: number}}}
                  at: {type: number}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {description: "already_answered, questionnaire_not_due (field /trial_index) or consent_required", content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}}
  /api/participant/withdraw:
    post:
      security: [{accessCode: []}]
      summary: "The participant withdraws: everything of theirs is deleted and their access code stops working"
      description: >-
        Their live sessions on this server are aborted first; then in one transaction their
        runs (samples, inputs, jobs, validity), consent record, questionnaire answers and
        comprehension attempts are deleted, their row kept as a tombstone (state withdrawn,
        withdrawn_at; code and external id, so the id cannot enrol again) with a fresh access
        code nobody holds and params/prechecks cleared, and the audit entry (by participant)
        written. The body is empty (or {}). Afterwards the old code is 403 forbidden everywhere.
      requestBody:
        required: false
        content: {application/json: {schema: {type: object, additionalProperties: false}}}
      responses:
        "200":
          description: withdrawn
          content:
            application/json:
              schema:
                type: object
                required: [withdrawn, deleted]
                properties:
                  withdrawn: {type: boolean, enum: [true]}
                  deleted: {$ref: "#/components/schemas/DeletedCounts"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "409": {description: "run_live: a run of theirs is being recorded by another server sharing the database; try again", content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}}
  /api/audit:
    get:
      security: [{adminKey: []}]
      summary: "The audit log of withdrawals and deletions, newest first (never the deleted data)"
      parameters:
        - {name: limit, in: query, schema: {type: integer, minimum: 1, maximum: 1000, default: 100}}
        - {name: offset, in: query, schema: {type: integer, minimum: 0, default: 0}}
      responses:
        "200":
          description: the entries and their total count
          content:
            application/json:
              schema:
                type: object
                required: [entries, total, limit, offset]
                properties:
                  entries: {type: array, items: {$ref: "#/components/schemas/AuditEntry"}}
                  total: {type: integer}
                  limit: {type: integer}
                  offset: {type: integer}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
  /api/experiments/{id}/export:
    parameters:
      - {name: id, in: path, required: true, schema: {type: string}}
    get:
      security: [{adminKey: []}]
      summary: "Everything of the experiment as tidy CSV files in one zip, with a data dictionary (docs/EXPERIMENTS.md, Data rights and export)"
      description: >-
        Content-Disposition attachment; filename="<name>-<id>.zip". Deflated members:
        participants.csv, trials.csv, runs.csv, samples.csv, inputs.csv, identification.csv,
        questionnaires.csv, consent.csv, prechecks.csv, comprehension.csv, data_dictionary.csv
        (file, column, type, unit, description for every column of every file). Read from one
        snapshot of the database. Withdrawn participants are not in it.
      responses:
        "200": {description: the zip, content: {application/zip: {schema: {type: string, format: binary}}}}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
        "413": {description: "export_too_large: the zip would need ZIP64 (a file past 4 GiB)", content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}}
  /api/batches:
    description: >-
      Batches run a sweep of model-operator runs at full speed on the job workers: every
      combination of the scenarios and the sweep's values is one `simulate` job, which stores its
      run (operator model) and queues its identification. Every /api/batches operation needs the
      admin key. See docs/BATCHES.md.
    post:
      security: [{adminKey: []}]
      summary: Run a sweep (at most 1000 runs per batch)
      description: >-
        The whole request is checked before anything is queued; every combination's scenario is
        parsed, and an error of the scenario parser is reported at the place in this body the
        value came from (a sweep value /sweep/K_P/2, a range /sweep/K_P, an inline scenario's
        field /scenarios/0/video_delay). Combinations are enumerated scenario by scenario, the
        sweep's parameters in alphabetical order with the last varying fastest.
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              required: [scenarios]
              additionalProperties: false
              properties:
                name: {type: string, maxLength: 200}
                scenarios:
                  type: array
                  minItems: 1
                  maxItems: 50
                  items:
                    oneOf:
                      - {type: string, description: a preset name (GET /api/scenarios)}
                      - {type: object, description: a scenario document}
                duration: {type: number, description: "overrides every scenario's duration [s]"}
                sweep:
                  type: object
                  description: >-
                    parameter -> a list of 1..1000 values, or a range {from, to, steps} (steps in
                    1..1000, evenly spaced, both ends included; seeds: {from, to}, every integer).
                    K_P, K_I, K_D: a number (all three modes) or [x, y, psi]; K_P_x, K_P_y, K_P_psi
                    (and K_I_*, K_D_*): one mode; T_dh, T_hat_d, T_hat_dh, feedforward_gain,
                    remnant_std (operator), video_delay, duration: numbers; camera: inboard or
                    external; seed: the disturbance seed (non-negative integer).
                  additionalProperties:
                    oneOf:
                      - {type: array, minItems: 1, maxItems: 1000}
                      - type: object
                        required: [from, to]
                        properties:
                          from: {type: number}
                          to: {type: number}
                          steps: {type: integer, minimum: 1, maximum: 1000}
                identify:
                  description: identification options of POST /api/jobs (without run_id and timeout_s), or false for none
                  default: {method: time}
                  oneOf:
                    - {type: object}
                    - {type: boolean, enum: [false]}
                timeout_s: {type: number, minimum: 0.01, maximum: 86400, default: 600, description: "each job's time limit per attempt [s]"}
            example:
              name: K_P sweep
              scenarios: [paper_marks_inboard]
              duration: 60
              sweep:
                K_P: {from: 0.8, to: 1.6, steps: 5}
                camera: [inboard, external]
                seed: {from: 1, to: 3}
              identify: {method: time}
      responses:
        "201": {description: "the batch (as GET /api/batches/{id}, without summary)", content: {application/json: {schema: {$ref: "#/components/schemas/Batch"}}}}
        "400": {description: "invalid_json, invalid_batch, invalid_document, invalid_option, batch_too_large (field names what)", content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
    get:
      security: [{adminKey: []}]
      summary: Batches, newest first (without request and summary)
      parameters:
        - {name: limit, in: query, schema: {type: integer, minimum: 1, maximum: 1000, default: 50}}
        - {name: offset, in: query, schema: {type: integer, minimum: 0, default: 0}}
      responses:
        "200":
          description: a page of batches
          content:
            application/json:
              schema:
                type: object
                required: [batches, total, limit, offset]
                properties:
                  batches: {type: array, items: {$ref: "#/components/schemas/Batch"}}
                  total: {type: integer}
                  limit: {type: integer}
                  offset: {type: integer}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
  /api/batches/{id}:
    parameters:
      - {name: id, in: path, required: true, schema: {type: integer, minimum: 1}}
    get:
      security: [{adminKey: []}]
      summary: A batch with its status, counts, progress and summary table
      responses:
        "200": {description: the batch, content: {application/json: {schema: {$ref: "#/components/schemas/Batch"}}}}
        "404": {$ref: "#/components/responses/NotFound"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
  /api/batches/{id}/results:
    parameters:
      - {name: id, in: path, required: true, schema: {type: integer, minimum: 1}}
      - {name: format, in: query, schema: {type: string, enum: [json, csv], default: json}}
    get:
      security: [{adminKey: []}]
      summary: "The summary table as a download: JSON {batch, rows} or CSV (one row per combination)"
      description: >-
        CSV columns: index, scenario, camera, sweep_<parameter> (one per swept parameter; a gain
        vector as x;y;psi), job_id, status, run_id, run_status, duration, marks_reached,
        marks_total, mse_x_m2, mse_y_m2, mse_psi_deg2, saturation_fraction, ident_job_id,
        ident_status, model, K_P_x, K_P_y, K_P_psi, K_I_x, K_I_y, K_I_psi, K_D_x, K_D_y, K_D_psi,
        mse_ident_x, mse_ident_y, mse_ident_psi, error.
      responses:
        "200":
          description: the rows
          content:
            application/json:
              schema:
                type: object
                properties:
                  batch: {$ref: "#/components/schemas/Batch"}
                  rows: {type: array, items: {$ref: "#/components/schemas/BatchRow"}}
            text/csv: {schema: {type: string}}
        "400": {$ref: "#/components/responses/BadRequest"}
        "404": {$ref: "#/components/responses/NotFound"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
  /api/batches/{id}/cancel:
    parameters:
      - {name: id, in: path, required: true, schema: {type: integer, minimum: 1}}
    post:
      security: [{adminKey: []}]
      summary: Cancel the batch's queued and running jobs (runs already stored stay)
      responses:
        "200": {description: "the batch, now cancelled, with cancelled_jobs: how many jobs were cancelled", content: {application/json: {schema: {$ref: "#/components/schemas/Batch"}}}}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {description: "batch_ended: done or cancelled already", content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
components:
  securitySchemes:
    adminKey: {type: http, scheme: bearer, description: "the admin key (see /api/jobs)"}
    accessCode: {type: http, scheme: bearer, description: "a participant's access code (POST /api/experiments/{id}/participants)"}
    sessionToken: {type: http, scheme: bearer, description: "a live session's token (POST /api/sessions): reads that session's run"}
  schemas:
    Job:
      type: object
      required: [id, kind, run_id, origin, status, options, progress, attempts, max_attempts, timeout_s, batch_id, error, created_at, started_at, ended_at]
      properties:
        id: {type: integer}
        kind: {type: string, enum: [identify, simulate], description: "simulate: a batch's run (stores it, then queues its identification)"}
        run_id: {type: string, nullable: true, description: "identify: the run; simulate: the run it stored (null until then)"}
        origin: {type: string, enum: [auto, api, batch], description: "auto: queued by the server for a completed human run; batch: by a batch"}
        timeout_s: {type: number, description: "the time limit per attempt [s] (600 unless set)"}
        batch_id: {type: integer, nullable: true}
        status: {type: string, enum: [queued, running, done, failed, cancelled]}
        options: {type: object, description: the options as normalised (defaults filled in)}
        progress: {type: number, minimum: 0, maximum: 1, description: "0.1 run read, 0.2 run prepared, 0.95 fitted, 1 done"}
        attempts: {type: integer}
        max_attempts: {type: integer}
        error: {type: string, nullable: true, description: why the last attempt failed}
        created_at: {type: number, description: "[Unix ms]"}
        started_at: {type: number, nullable: true, description: "the last claim [Unix ms]"}
        ended_at: {type: number, nullable: true}
        result: {type: object, nullable: true, description: "GET /api/jobs/{id} only: the identification result (ident_json)"}
    Batch:
      type: object
      required: [id, name, status, combinations, identify, counts, progress, created_at, cancelled_at]
      properties:
        id: {type: integer}
        name: {type: string, nullable: true}
        status: {type: string, enum: [queued, running, done, failed, cancelled], description: "from its jobs: queued until one starts; done when every job has ended; failed when they have and one failed on storage"}
        error: {type: string, nullable: true, description: "failed: the first job that failed on storage and its reason (\"job 2: storage: the run could not be stored (the disk is full)\")"}
        combinations: {type: integer, description: runs the batch makes}
        identify: {type: boolean}
        counts:
          type: object
          description: "jobs by kind and status: {simulate: {queued, running, done, failed, cancelled}, identify: {...}}"
        progress: {type: number, minimum: 0, maximum: 1, description: "ended jobs plus running jobs' progress, over combinations x (1 or 2)"}
        created_at: {type: number}
        cancelled_at: {type: number, nullable: true}
        request: {type: object, description: the request as accepted (not in the list)}
        summary: {type: array, items: {$ref: "#/components/schemas/BatchRow"}, description: "GET /api/batches/{id} only"}
        cancelled_jobs: {type: integer, description: POST .../cancel only}
    BatchRow:
      type: object
      properties:
        index: {type: integer}
        scenario: {type: string}
        camera: {type: string}
        parameters: {type: object, description: "the swept values of this combination (gains as [x, y, psi])"}
        job_id: {type: integer, description: the simulate job}
        status: {type: string, description: the simulate job's status}
        error: {type: string, nullable: true}
        run_id: {type: string, nullable: true}
        run_status: {type: string, enum: [completed, failed]}
        summary: {type: object, nullable: true, description: "duration, marks_reached, marks_total, mse {x_m2, y_m2, psi_deg2}, saturation_fraction"}
        identification:
          type: object
          nullable: true
          description: "the run's identification: job_id, status, error, model, K_P, K_I, K_D, mse_identified ([x, y, psi], of the first model); omega_c [rad/s] and phase_margin_deg ([x, y, psi]) of a forced run's manual-control analysis (null without one, or where a mode has no crossover)"
    IdentificationEntry:
      type: object
      required: [job_id, domain, status, progress, attempts, error, result]
      properties:
        job_id: {type: integer}
        domain: {type: string, enum: [time, frequency, both]}
        status: {type: string, enum: [queued, running, done, failed, cancelled]}
        progress: {type: number}
        attempts: {type: integer}
        error: {type: string, nullable: true}
        result: {type: object, nullable: true, description: "ident_json of the result when done (request, converged, warnings, time, frequency_complex, frequency_magnitude, models)"}
    Error:
      type: object
      required: [error]
      properties:
        error:
          type: object
          required: [code, message]
          properties:
            code:
              type: string
              enum: [invalid_json, invalid_document, invalid_parameter, unauthorized, forbidden, not_found,
                     method_not_allowed, conflict, payload_too_large, server_full, shutting_down, internal,
                     invalid_option, unknown_run, run_not_ended, job_ended, jobs_unavailable,
                     duplicate_participant, trial_out_of_order, trial_running, experiments_unavailable,
                     invalid_batch, batch_too_large, batch_ended, too_many_connections, server_busy,
                     storage_full, storage_unavailable, storage_corrupt, run_damaged,
                     enrolment_closed, quota_full, consent_required, consent_changed, comprehension_required,
                     questionnaire_pending, questionnaire_not_due, already_answered, run_live, export_too_large]
            message: {type: string}
            field: {type: string, description: "JSON pointer into the body, or the query parameter"}
    DeletedCounts:
      type: object
      description: "rows removed, by kind (samples: ticks; each present for the kinds its action removes)"
      properties:
        runs: {type: integer}
        samples: {type: integer}
        inputs: {type: integer}
        jobs: {type: integer}
        answers: {type: integer}
        consent: {type: integer}
        comprehension: {type: integer}
        participants: {type: integer}
        experiments: {type: integer}
    AuditEntry:
      type: object
      required: [id, at, action, by, experiment_id, participant, run_ids, counts]
      properties:
        id: {type: integer}
        at: {type: number, description: "Unix ms"}
        action: {type: string, enum: [withdraw, delete_participant, delete_run, delete_experiment]}
        by: {type: string, enum: [participant, admin]}
        experiment_id: {type: string, nullable: true}
        participant: {type: string, nullable: true, description: "the participant's code (never their external id)"}
        run_ids: {type: array, items: {type: string}}
        counts: {$ref: "#/components/schemas/DeletedCounts"}
    Deletion:
      type: object
      required: [deleted, audit]
      properties:
        deleted: {$ref: "#/components/schemas/DeletedCounts"}
        audit: {$ref: "#/components/schemas/AuditEntry"}
    Session:
      type: object
      required: [id, state, scenario_name, camera, t_sim, duration, created_at]
      properties:
        id: {type: string}
        state: {type: string, enum: [ready, running, ended]}
        scenario_name: {type: string}
        camera: {type: string, enum: [inboard, external]}
        t_sim: {type: number}
        duration: {type: number, nullable: true, description: "the scenario's; null only for another server's session whose scenario has none"}
        created_at: {type: number}
        server: {type: string, nullable: true, description: "several servers on one PostgreSQL database (docs/SCALING.md): the --instance name of the server that holds the session (null: unnamed); the list then spans the servers"}
    RunHeader:
      type: object
      required: [id, status, scenario_name, camera, operator, created_at, ended_at, duration, summary]
      properties:
        id: {type: string}
        status: {type: string, enum: [running, completed, aborted, interrupted, failed]}
        scenario_name: {type: string}
        camera: {type: string, enum: [inboard, external]}
        operator: {type: string, enum: [human, model]}
        participant: {type: string, nullable: true}
        experiment_id: {type: string, nullable: true, description: "the experiment of the run's trial; null for free runs"}
        trial_index: {type: integer, nullable: true}
        created_at: {type: number}
        ended_at: {type: number, nullable: true}
        duration: {type: number}
        summary: {type: object, nullable: true}
    Trial:
      type: object
      required: [index, label, scenario_name, camera, duration]
      properties:
        index: {type: integer}
        label: {type: string}
        scenario_name: {type: string}
        camera: {type: string, enum: [inboard, external]}
        duration: {type: number}
    TrialStatus:
      type: object
      required: [index, status, run_id]
      properties:
        index: {type: integer}
        status: {type: string, enum: [pending, running, completed, invalid, aborted, interrupted, failed], description: "invalid: completed, but below the study's validity criteria (invalid_reason); it stays next"}
        run_id: {type: string, nullable: true, description: "the run the status is of (the completed one, else the latest)"}
        practice: {type: boolean}
        position: {type: integer, description: "its place in the participant's order"}
        invalid_reason: {type: string, nullable: true, enum: [too_short, inactive, null]}
    Experiment:
      type: object
      required: [id, name, instructions, consent, break_seconds, created_at, trials, participants]
      properties:
        id: {type: string}
        name: {type: string}
        instructions: {type: string}
        consent: {type: string}
        break_seconds: {type: number}
        created_at: {type: number}
        trials: {type: array, items: {$ref: "#/components/schemas/Trial"}}
        participants: {type: integer, description: how many have joined}
        consent_version: {type: string}
        study: {$ref: "#/components/schemas/Study"}
        public_link: {type: string, nullable: true, description: "/experiment.html?study=<id> when the study has enrolment"}
    ParticipantState: {type: string, enum: [enrolled, screened_out, consented, in_progress, completed, withdrawn]}
    Consent:
      type: object
      nullable: true
      properties:
        at: {type: number, description: "[Unix ms]"}
        version: {type: string}
        text_sha256: {type: string}
    ParticipantSummary:
      type: object
      required: [code, created_at]
      properties:
        code: {type: string}
        created_at: {type: number}
        source: {type: string, enum: [personal, public]}
        external_id: {type: string, nullable: true}
        params: {type: object, additionalProperties: {type: string}}
        state: {$ref: "#/components/schemas/ParticipantState"}
        withdrawn_at: {type: number, nullable: true}
        order: {type: array, items: {type: integer}}
        order_seed: {type: integer, nullable: true}
        latin_row: {type: integer, nullable: true}
        consent: {$ref: "#/components/schemas/Consent"}
        prechecks: {type: object, nullable: true}
        next: {type: integer, nullable: true}
        trials: {type: array, items: {$ref: "#/components/schemas/TrialStatus"}}
    Enrolment:
      type: object
      required: [code, access_code, link, rejoined]
      properties:
        code: {type: string, example: S0001}
        access_code: {type: string}
        link: {type: string, example: "/experiment.html?access=<access_code>"}
        rejoined: {type: boolean}
        state: {$ref: "#/components/schemas/ParticipantState"}
    Prechecks:
      type: object
      properties:
        webgl: {type: boolean, default: true}
        min_fps: {type: number, minimum: 1, maximum: 240, nullable: true}
        min_width: {type: integer, minimum: 1, maximum: 10000, nullable: true}
        min_height: {type: integer, minimum: 1, maximum: 10000, nullable: true}
        input: {type: string, nullable: true, enum: [any, gamepad, keyboard, pointer, null], default: any, description: "the input device that must be present; null (no prechecks block at all): not checked"}
        max_rtt_ms: {type: number, minimum: 1, maximum: 60000, nullable: true}
    QuestionnaireWhen:
      oneOf:
        - {type: string, enum: [before_trials, after_each_trial, after_trials]}
        - {type: object, required: [after_trial], properties: {after_trial: {type: integer, minimum: 0}}}
    Item:
      type: object
      required: [id, type, label]
      properties:
        id: {type: string, pattern: "^[A-Za-z0-9_-]{1,32}$"}
        type: {type: string, enum: [likert, slider, choice, text, pairs], description: "pairs: only the NASA-TLX weights (built in)"}
        label: {type: string}
        description: {type: string}
        optional: {type: boolean, default: false}
        points: {type: integer, minimum: 2, maximum: 11, description: "likert (default 7)"}
        left: {type: string}
        right: {type: string}
        min: {type: number, description: "slider (default 0)"}
        max: {type: number, description: "slider (default 100)"}
        step: {type: number, description: "slider (default 1)"}
        choices: {type: array, items: {type: string}, description: "choice: 2..50"}
        max_length: {type: integer, description: "text (default 2000)"}
        pairs: {type: array, items: {type: array, items: {type: string}}, description: "pairs: the 15 pairs [a, b] of the TLX subscales"}
    Questionnaire:
      type: object
      required: [id, kind, when]
      properties:
        id: {type: string, pattern: "^[A-Za-z0-9_-]{1,32}$"}
        kind: {type: string, enum: [nasa_tlx, demographics, custom]}
        when: {$ref: "#/components/schemas/QuestionnaireWhen"}
        title: {type: string, nullable: true}
        weights: {type: boolean, description: "nasa_tlx: also the 15 pairwise comparisons"}
        items: {type: array, items: {$ref: "#/components/schemas/Item"}, description: "custom: 1..50 (built in for nasa_tlx and demographics)"}
    StudyRequest:
      type: object
      additionalProperties: false
      description: "an online study (docs/EXPERIMENTS.md, Online studies); every field optional (null: unset)"
      properties:
        order: {type: string, enum: [fixed, random, latin_square], default: fixed}
        enrolment:
          type: object
          nullable: true
          additionalProperties: false
          description: "absent or null: no public link"
          properties:
            open: {type: boolean, default: true}
            quota: {type: integer, minimum: 1, maximum: 100000, nullable: true}
            id_param: {type: string, default: PROLIFIC_PID}
            extra_params: {type: array, items: {type: string}, default: [STUDY_ID, SESSION_ID]}
        completion_url: {type: string, nullable: true, description: "http(s)"}
        completion_code: {type: string, nullable: true, maxLength: 64}
        screened_out_url: {type: string, nullable: true, description: "http(s)"}
        screened_out_code: {type: string, nullable: true, maxLength: 64}
        prechecks: {$ref: "#/components/schemas/Prechecks"}
        comprehension:
          type: object
          nullable: true
          description: "question, choices (2..10) and answer (the right choice's index; required when creating, never shown to participants)"
          properties:
            question: {type: string}
            choices: {type: array, minItems: 2, maxItems: 10, items: {type: string}}
            answer: {type: integer, minimum: 0}
        validity:
          type: object
          additionalProperties: false
          properties:
            min_seconds: {type: number, nullable: true, description: "of simulated time [s]"}
            min_input_activity: {type: number, nullable: true, minimum: 0, maximum: 1, description: "the share of applied inputs with some |axis| > 0.02"}
        questionnaires: {type: array, maxItems: 20, items: {$ref: "#/components/schemas/Questionnaire"}}
    Study:
      description: "the normalised study block (defaults filled in, built-in items expanded; to a participant without the comprehension answer)"
      allOf:
        - {$ref: "#/components/schemas/StudyRequest"}
    Report:
      type: object
      required: [experiment, participants, overall, pending_jobs, failed_jobs]
      properties:
        experiment: {$ref: "#/components/schemas/Experiment"}
        participants:
          type: array
          items:
            type: object
            required: [code, table1, table2, table3, jobs, runs_completed]
            properties:
              code: {type: string}
              runs_completed: {type: integer}
              jobs: {type: object, description: "the identification jobs of their completed runs by status: queued, running, done, failed, cancelled"}
              table1: {type: array, items: {$ref: "#/components/schemas/Table1Row"}}
              table2: {type: array, items: {$ref: "#/components/schemas/Table2Row"}}
              table3: {type: array, items: {$ref: "#/components/schemas/Table3Row"}}
              manual_control: {type: array, items: {$ref: "#/components/schemas/ManualControlRow"}, description: "per camera and mode, only where a run's identification carries manual_control (multisine forcing); empty for an experiment without"}
              tlx: {type: array, items: {$ref: "#/components/schemas/TlxRow"}, description: "per camera: the mean of their after-each-trial NASA-TLX answers"}
        overall:
          type: object
          description: "the same rows over participants: the mean of their values, with *_sd (sample standard deviation) and *_ci95 (Student-t 95% interval of the mean), null with fewer than two, and participants"
          properties:
            table1: {type: array, items: {$ref: "#/components/schemas/Table1Row"}}
            table2: {type: array, items: {$ref: "#/components/schemas/Table2Row"}}
            table3: {type: array, items: {$ref: "#/components/schemas/Table3Row"}}
            manual_control: {type: array, items: {$ref: "#/components/schemas/ManualControlRow"}}
            tlx: {type: array, items: {$ref: "#/components/schemas/TlxRow"}}
        tlx: {type: array, items: {$ref: "#/components/schemas/TlxRow"}, description: "the overall NASA-TLX rows again (as overall.tlx)"}
        pending_jobs: {type: integer, description: identification jobs still queued or running}
        failed_jobs: {type: integer}
    TlxRow:
      type: object
      description: "NASA-TLX per camera from the after_each_trial answers (practice trials left out); overall: the mean over participants with *_sd and *_ci95 (null with fewer than two)"
      required: [camera, raw_tlx, weighted_tlx, subscales, answers]
      properties:
        camera: {type: string, enum: [inboard, external]}
        raw_tlx: {type: number, nullable: true}
        raw_tlx_sd: {type: number, nullable: true}
        raw_tlx_ci95: {type: array, nullable: true, items: {type: number}}
        weighted_tlx: {type: number, nullable: true}
        weighted_tlx_sd: {type: number, nullable: true}
        weighted_tlx_ci95: {type: array, nullable: true, items: {type: number}}
        subscales: {type: object, additionalProperties: {type: number, nullable: true}, description: "mental, physical, temporal, performance, effort, frustration: their means"}
        participants: {type: integer}
        answers: {type: integer}
    Table1Row:
      type: object
      description: "identified PID gains (paper Table 1); per participant the mean over their runs"
      required: [camera, domain, mode, K_P, K_I, K_D, K_P_ci95, K_I_ci95, K_D_ci95, runs]
      properties:
        camera: {type: string, enum: [inboard, external]}
        domain: {type: string, enum: [time, frequency]}
        mode: {type: string, enum: [x, y, psi]}
        K_P: {type: number, nullable: true}
        K_I: {type: number, nullable: true}
        K_D: {type: number, nullable: true}
        K_P_ci95: {type: array, items: {type: number}, nullable: true, description: "one run: the time-domain fit's own interval; several: the t interval of their mean"}
        K_I_ci95: {type: array, items: {type: number}, nullable: true}
        K_D_ci95: {type: array, items: {type: number}, nullable: true}
        units: {type: object}
        runs: {type: integer}
        withheld: {type: object, description: "per gain (K_P, K_I, K_D): runs whose value a withholding identification flag kept out of the mean"}
        withheld_reasons: {type: array, items: {type: string}, description: "the codes of those flags (core/IDENTIFICATION.md), e.g. input_clamped, mode_not_excited, param_at_bound"}
    Table2Row:
      type: object
      description: "MSE model vs recorded on the identified and the non-identified interval (paper Table 2)"
      required: [camera, domain, mode, mse_identified, mse_non_identified, runs]
      properties:
        camera: {type: string}
        domain: {type: string}
        mode: {type: string}
        mse_identified: {type: number, nullable: true}
        mse_non_identified: {type: number, nullable: true, description: "null when the window is the whole run"}
        unit: {type: string, enum: ["m^2", "deg^2"]}
        runs: {type: integer}
    Table3Row:
      type: object
      description: "MSE of the time-domain model over the whole run per mode and camera (paper Table 3)"
      required: [camera, mode, mse, unit, runs]
      properties:
        camera: {type: string}
        mode: {type: string}
        domain: {type: string, enum: [time]}
        mse: {type: number, nullable: true}
        unit: {type: string, enum: ["m^2", "deg^2"]}
        runs: {type: integer}
        withheld: {type: integer, description: "runs whose mode the identification withheld (a data flag: the mode was not fitted, so its model has no MSE), kept out of the mean"}
        withheld_reasons: {type: array, items: {type: string}, description: "the codes of those flags, e.g. mode_not_excited"}
    ManualControlRow:
      type: object
      description: >-
        Manual control (runs flown with multisine forcing): per participant the mean over their
        completed runs whose newest done identification job carries a manual_control object;
        overall the mean of the participants' values with *_sd and *_ci95. omega_c [rad/s] and
        phase_margin_deg [deg] are the crossover the analysis measured (when found), tau_e [s]
        the crossover model's, K_p [deg/m, deg/deg], T_L [s], tau [s], omega_nm [rad/s] the
        frequency-domain precision model's. *_ci95: one run, the fit's own interval (null for the
        crossover, which has an se); several, the Student-t interval of their mean.
      required: [camera, mode, domain, omega_c, phase_margin_deg, tau_e, K_p, T_L, tau, omega_nm, units, runs, excluded, excluded_reasons]
      properties:
        camera: {type: string, enum: [inboard, external]}
        mode: {type: string, enum: [x, y, psi]}
        domain: {type: string, enum: [frequency]}
        omega_c: {type: number, nullable: true}
        omega_c_ci95: {type: array, items: {type: number}, nullable: true}
        phase_margin_deg: {type: number, nullable: true}
        phase_margin_deg_ci95: {type: array, items: {type: number}, nullable: true}
        tau_e: {type: number, nullable: true}
        tau_e_ci95: {type: array, items: {type: number}, nullable: true}
        K_p: {type: number, nullable: true}
        K_p_ci95: {type: array, items: {type: number}, nullable: true}
        T_L: {type: number, nullable: true}
        T_L_ci95: {type: array, items: {type: number}, nullable: true}
        tau: {type: number, nullable: true}
        tau_ci95: {type: array, items: {type: number}, nullable: true}
        omega_nm: {type: number, nullable: true}
        omega_nm_ci95: {type: array, items: {type: number}, nullable: true}
        units: {type: object}
        runs: {type: integer}
        participants: {type: integer, description: overall rows only}
        excluded: {type: object, description: "per quantity: runs whose value is not in the mean (no crossover found, the fit not ok, the parameter at a search bound)"}
        excluded_reasons: {type: array, items: {type: string, enum: [no_crossover, fit_failed, at_bound, missing]}}
  responses:
    BadRequest: {description: "invalid_json (also a body nested deeper than 64 levels), invalid_document or invalid_parameter (field names what)", content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}}
    Unauthorized: {description: unauthorized, content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}}
    Forbidden: {description: "forbidden: the credential is not the admin key, or does not reach this resource", content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}}
    NotFound: {description: not_found, content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}}
    TooLarge: {description: payload_too_large, content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}}
    Unavailable: {description: "server_full, shutting_down, or a storage failure: storage_unavailable (the database cannot take writes; a session is never accepted then), storage_full; at accept, too_many_connections or server_busy", content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}}
