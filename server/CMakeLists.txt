# The server side, one folder = one CMake target = one layer, dependencies one way
# (server/README.md draws the picture; tests/layers_test.sh refuses a backwards include):
#
#   cli  ->  net  ->  app  ->  {live, jobs}  ->  storage  ->  io  ->  core
#
# A target links only the layers below it, so the link graph has no backwards edge either.
include(${PROJECT_SOURCE_DIR}/cmake/embed.cmake)

# rovlab_layer(NAME SOURCES src... LINKS target...): one layer's static library, its headers
# under include/rovlab/<layer>/, linking (publicly) only the targets it names, all below it
function(rovlab_layer name)
  cmake_parse_arguments(PARSE_ARGV 1 L "" "" "SOURCES;LINKS")
  add_library(${name} STATIC ${L_SOURCES})
  target_include_directories(${name} PUBLIC include)
  target_link_libraries(${name} PUBLIC ${L_LINKS} PRIVATE rovlab_options)
endfunction()

# ---- embedded at build time (listed, never globbed) -------------------------------------------
set(ROVLAB_VEHICLE_PRESETS
  ${CMAKE_CURRENT_SOURCE_DIR}/presets/vehicles/bluerov2_heavy.json)
set(ROVLAB_SCENARIO_PRESETS
  ${CMAKE_CURRENT_SOURCE_DIR}/presets/scenarios/paper_marks_inboard.json
  ${CMAKE_CURRENT_SOURCE_DIR}/presets/scenarios/paper_marks_external.json
  ${CMAKE_CURRENT_SOURCE_DIR}/presets/scenarios/paper_random_inboard.json
  ${CMAKE_CURRENT_SOURCE_DIR}/presets/scenarios/paper_random_external.json
  ${CMAKE_CURRENT_SOURCE_DIR}/presets/scenarios/multisine_target_inboard.json
  ${CMAKE_CURRENT_SOURCE_DIR}/presets/scenarios/multisine_target_external.json
  ${CMAKE_CURRENT_SOURCE_DIR}/presets/scenarios/multisine_disturbance_inboard.json
  ${CMAKE_CURRENT_SOURCE_DIR}/presets/scenarios/multisine_disturbance_external.json
  ${CMAKE_CURRENT_SOURCE_DIR}/presets/scenarios/open_loop_surge.json)
rovlab_embed(vehicles_cpp rovlab::io embedded_vehicles ${ROVLAB_VEHICLE_PRESETS})
rovlab_embed(scenarios_cpp rovlab::io embedded_scenarios ${ROVLAB_SCENARIO_PRESETS})
# the migrations, applied in order (each once, in a transaction)
set(ROVLAB_MIGRATIONS
  ${PROJECT_SOURCE_DIR}/migrations/0001_init.sql
  ${PROJECT_SOURCE_DIR}/migrations/0002_jobs.sql
  ${PROJECT_SOURCE_DIR}/migrations/0003_batches.sql
  ${PROJECT_SOURCE_DIR}/migrations/0004_experiments.sql
  ${PROJECT_SOURCE_DIR}/migrations/0005_input_tick.sql
  ${PROJECT_SOURCE_DIR}/migrations/0006_auto_jobs_from_cpp.sql
  ${PROJECT_SOURCE_DIR}/migrations/0007_job_headline.sql
  ${PROJECT_SOURCE_DIR}/migrations/0008_job_leases.sql
  ${PROJECT_SOURCE_DIR}/migrations/0009_instances.sql
  ${PROJECT_SOURCE_DIR}/migrations/0010_job_wakeups.sql
  ${PROJECT_SOURCE_DIR}/migrations/0011_studies.sql
  ${PROJECT_SOURCE_DIR}/migrations/0012_audit.sql)
rovlab_embed(migrations_cpp rovlab::io embedded_migrations ${ROVLAB_MIGRATIONS})
# their PostgreSQL twins, one for one (same numbers, same meaning)
set(ROVLAB_PG_MIGRATIONS
  ${PROJECT_SOURCE_DIR}/migrations/pg/0001_init.sql
  ${PROJECT_SOURCE_DIR}/migrations/pg/0002_jobs.sql
  ${PROJECT_SOURCE_DIR}/migrations/pg/0003_batches.sql
  ${PROJECT_SOURCE_DIR}/migrations/pg/0004_experiments.sql
  ${PROJECT_SOURCE_DIR}/migrations/pg/0005_input_tick.sql
  ${PROJECT_SOURCE_DIR}/migrations/pg/0006_auto_jobs_from_cpp.sql
  ${PROJECT_SOURCE_DIR}/migrations/pg/0007_job_headline.sql
  ${PROJECT_SOURCE_DIR}/migrations/pg/0008_job_leases.sql
  ${PROJECT_SOURCE_DIR}/migrations/pg/0009_instances.sql
  ${PROJECT_SOURCE_DIR}/migrations/pg/0010_job_wakeups.sql
  ${PROJECT_SOURCE_DIR}/migrations/pg/0011_studies.sql
  ${PROJECT_SOURCE_DIR}/migrations/pg/0012_audit.sql)
rovlab_embed(pg_migrations_cpp rovlab::io embedded_pg_migrations ${ROVLAB_PG_MIGRATIONS})
# the API documents the server serves
set(ROVLAB_API_DOCS
  ${PROJECT_SOURCE_DIR}/api/openapi.yaml
  ${PROJECT_SOURCE_DIR}/api/run.schema.json
  ${PROJECT_SOURCE_DIR}/api/identification.schema.json)
set(ROVLAB_WS_SCHEMAS
  ${PROJECT_SOURCE_DIR}/api/ws/start.schema.json
  ${PROJECT_SOURCE_DIR}/api/ws/input.schema.json
  ${PROJECT_SOURCE_DIR}/api/ws/frame_ack.schema.json
  ${PROJECT_SOURCE_DIR}/api/ws/stop.schema.json
  ${PROJECT_SOURCE_DIR}/api/ws/ping.schema.json
  ${PROJECT_SOURCE_DIR}/api/ws/hello.schema.json
  ${PROJECT_SOURCE_DIR}/api/ws/frame.schema.json
  ${PROJECT_SOURCE_DIR}/api/ws/status.schema.json
  ${PROJECT_SOURCE_DIR}/api/ws/end.schema.json
  ${PROJECT_SOURCE_DIR}/api/ws/pong.schema.json
  ${PROJECT_SOURCE_DIR}/api/ws/error.schema.json)
rovlab_embed(api_docs_cpp rovlab::net embedded_api_docs ${ROVLAB_API_DOCS})
rovlab_embed(ws_schemas_cpp rovlab::net embedded_ws_schemas ${ROVLAB_WS_SCHEMAS})

# rovlab_asio: Asio and Beast compiled once; everything that includes them links this
add_library(rovlab_asio STATIC src/net/asio_beast.cpp)
target_compile_definitions(rovlab_asio PUBLIC
  BOOST_ASIO_SEPARATE_COMPILATION BOOST_BEAST_SEPARATE_COMPILATION BOOST_ASIO_NO_DEPRECATED)
target_link_libraries(rovlab_asio PUBLIC Boost::headers Threads::Threads)

# ---- io: documents (vehicles, scenarios, runs, identification results) <-> core structs ------
# no sockets, no SQL, no threads
rovlab_layer(rovlab_io
  SOURCES
    src/io/documents.cpp
    src/io/run_io.cpp
    src/io/ident_json.cpp
    ${vehicles_cpp}
    ${migrations_cpp}
    ${pg_migrations_cpp}
    ${scenarios_cpp}
  LINKS rovlab_core nlohmann_json::nlohmann_json)

# ---- storage: the only place SQL lives (runs, samples, inputs, jobs, batches, experiments) ----
rovlab_layer(rovlab_storage
  SOURCES
    src/storage/db.cpp
    src/storage/migrate.cpp
    src/storage/sample_codec.cpp
    src/storage/storage.cpp
    src/storage/jobs.cpp
    src/storage/experiments.cpp
    src/storage/deletion.cpp
    src/storage/export.cpp
    src/storage/pg.cpp
  LINKS rovlab_io SQLite::SQLite3 PkgConfig::LIBPQ Threads::Threads)

# ---- live: the real-time sessions (ticking on a strand, frames, the run written as it goes) ---
rovlab_layer(rovlab_live
  SOURCES
    src/live/token.cpp
    src/live/frames.cpp
    src/live/session.cpp
    src/live/session_state.cpp
    src/live/registry.cpp
    src/live/messages.cpp
  LINKS rovlab_storage rovlab_asio)

# ---- jobs: the worker pool and the job kinds (identify, simulate) ----------------------------
rovlab_layer(rovlab_jobs
  SOURCES
    src/jobs/identify_job.cpp
    src/jobs/simulate_job.cpp
    src/jobs/worker_pool.cpp
  LINKS rovlab_storage)

# ---- app: the services' rules (batches, trial order, the report), plain structs in and out --
rovlab_layer(rovlab_app
  SOURCES
    src/app/access.cpp
    src/app/batches.cpp
    src/app/job_options.cpp
    src/app/trials.cpp
    src/app/study.cpp
    src/app/report.cpp
    src/app/runs.cpp
    src/app/zip.cpp
    src/app/export.cpp
  LINKS rovlab_live rovlab_jobs)
# the export zip deflates with zlib (app/zip.cpp)
target_link_libraries(rovlab_app PRIVATE ZLIB::ZLIB)

# ---- net: listener, HTTP and WebSocket sessions, thin routes, static files --------------------
rovlab_layer(rovlab_net
  SOURCES
    src/net/static_files.cpp
    src/net/route_util.cpp
    src/net/router.cpp
    src/net/routes_jobs.cpp
    src/net/routes_batches.cpp
    src/net/routes_experiments.cpp
    src/net/routes_data.cpp
    src/net/listener.cpp
    src/net/http_session.cpp
    src/net/websocket_session.cpp
    src/net/server.cpp
    ${api_docs_cpp}
    ${ws_schemas_cpp}
  LINKS rovlab_app)
# gzip of static files (static_files.cpp)
target_link_libraries(rovlab_net PRIVATE ZLIB::ZLIB)

# ---- cli: the commands (simulate, identify, reproduce, serve) and the executable -------------
rovlab_layer(rovlab_cli
  SOURCES
    src/cli/command.cpp
    src/cli/simulate.cpp
    src/cli/identify.cpp
    src/cli/reproduce.cpp
    src/cli/serve.cpp
    src/cli/worker.cpp
  LINKS rovlab_net)
target_compile_definitions(rovlab_cli PRIVATE ROVLAB_DEFAULT_WEB_ROOT="${PROJECT_SOURCE_DIR}/web")

add_executable(rovlab src/cli/main.cpp)
target_link_libraries(rovlab PRIVATE rovlab_cli rovlab_options)
