include(${PROJECT_SOURCE_DIR}/cmake/embed.cmake)

# presets and migrations, embedded at build time (listed, never globbed)
set(ROVLAB_VEHICLE_PRESETS
  ${CMAKE_CURRENT_SOURCE_DIR}/presets/vehicles/bluerov2_heavy.json)
set(ROVLAB_SCENARIO_PRESETS
  ${CMAKE_CURRENT_SOURCE_DIR}/presets/scenarios/paper_marks_inboard.json
  ${CMAKE_CURRENT_SOURCE_DIR}/presets/scenarios/paper_marks_external.json
  ${CMAKE_CURRENT_SOURCE_DIR}/presets/scenarios/paper_random_inboard.json
  ${CMAKE_CURRENT_SOURCE_DIR}/presets/scenarios/paper_random_external.json
  ${CMAKE_CURRENT_SOURCE_DIR}/presets/scenarios/open_loop_surge.json)
rovlab_embed(vehicles_cpp embedded_vehicles ${ROVLAB_VEHICLE_PRESETS})
rovlab_embed(scenarios_cpp embedded_scenarios ${ROVLAB_SCENARIO_PRESETS})

# rovlab_io: documents (vehicles, scenarios, runs) <-> core structs; no sockets, no SQL
add_library(rovlab_io STATIC
  src/documents.cpp
  src/run_io.cpp
  ${vehicles_cpp}
  ${scenarios_cpp})
target_include_directories(rovlab_io PUBLIC include)
target_link_libraries(rovlab_io PUBLIC rovlab_core nlohmann_json::nlohmann_json PRIVATE rovlab_options)

# rovlab_cli: the commands (simulate, identify, reproduce), testable without the executable
add_library(rovlab_cli STATIC
  src/cli_simulate.cpp)
target_include_directories(rovlab_cli PUBLIC include)
target_link_libraries(rovlab_cli PUBLIC rovlab_io PRIVATE rovlab_options)

add_executable(rovlab src/main.cpp)
target_link_libraries(rovlab PRIVATE rovlab_cli rovlab_options)

# ---- issue 4: live sessions, HTTP/WebSocket server, SQLite storage ----------------------------
# migrations and the API documents the server serves, embedded at build time (listed, not globbed)
set(ROVLAB_MIGRATIONS
  ${PROJECT_SOURCE_DIR}/migrations/0001_init.sql)
list(APPEND ROVLAB_MIGRATIONS ${PROJECT_SOURCE_DIR}/migrations/0002_jobs.sql)  # issue 5: the job queue
list(APPEND ROVLAB_MIGRATIONS ${PROJECT_SOURCE_DIR}/migrations/0003_batches.sql)  # issue 5: batches, job timeouts
list(APPEND ROVLAB_MIGRATIONS ${PROJECT_SOURCE_DIR}/migrations/0004_experiments.sql)  # issue 5: experiments
list(APPEND ROVLAB_MIGRATIONS ${PROJECT_SOURCE_DIR}/migrations/0005_input_tick.sql)  # issue 12: the tick that applied an input
rovlab_embed(migrations_cpp embedded_migrations ${ROVLAB_MIGRATIONS})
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
rovlab_embed(api_docs_cpp embedded_api_docs ${ROVLAB_API_DOCS})
rovlab_embed(ws_schemas_cpp embedded_ws_schemas ${ROVLAB_WS_SCHEMAS})

# rovlab_asio: Asio and Beast compiled once; everything that includes them links this
add_library(rovlab_asio STATIC src/net/asio_beast.cpp)
target_compile_definitions(rovlab_asio PUBLIC
  BOOST_ASIO_SEPARATE_COMPILATION BOOST_BEAST_SEPARATE_COMPILATION BOOST_ASIO_NO_DEPRECATED)
target_link_libraries(rovlab_asio PUBLIC Boost::headers Threads::Threads)

# rovlab_storage: the only place SQL lives (runs, samples, inputs; migrations)
add_library(rovlab_storage STATIC
  src/storage/db.cpp
  src/storage/migrate.cpp
  src/storage/sample_codec.cpp
  src/storage/storage.cpp
  ${migrations_cpp})
target_include_directories(rovlab_storage PUBLIC include)
target_link_libraries(rovlab_storage PUBLIC rovlab_core SQLite::SQLite3 Threads::Threads PRIVATE rovlab_options)

# rovlab_server: live sessions, the network layer and `rovlab serve`
add_library(rovlab_server STATIC
  src/live/token.cpp
  src/live/frames.cpp
  src/live/session.cpp
  src/live/registry.cpp
  src/net/static_files.cpp
  src/net/router.cpp
  src/net/listener.cpp
  src/net/http_session.cpp
  src/net/websocket_session.cpp
  src/net/server.cpp
  src/serve.cpp
  ${api_docs_cpp}
  ${ws_schemas_cpp})
target_include_directories(rovlab_server PUBLIC include)
target_link_libraries(rovlab_server PUBLIC rovlab_io rovlab_storage rovlab_asio PRIVATE rovlab_options)
target_compile_definitions(rovlab_server PRIVATE ROVLAB_DEFAULT_WEB_ROOT="${PROJECT_SOURCE_DIR}/web")
target_link_libraries(rovlab PRIVATE rovlab_server)
target_compile_definitions(rovlab PRIVATE ROVLAB_HAVE_SERVE)

# identification commands (issue 3): rovlab identify, rovlab reproduce, the result as JSON
target_sources(rovlab_cli PRIVATE
  src/cli_identify.cpp
  src/cli_reproduce.cpp
  src/ident_json.cpp)
target_compile_definitions(rovlab PRIVATE ROVLAB_HAVE_IDENTIFY)

# ---- issue 5: the job queue (SQL in rovlab_storage), its workers, the job routes --------------
target_sources(rovlab_storage PRIVATE src/storage/jobs.cpp)
add_library(rovlab_jobs STATIC
  src/jobs/identify_job.cpp
  src/jobs/simulate_job.cpp
  src/jobs/worker_pool.cpp)
target_include_directories(rovlab_jobs PUBLIC include)
target_link_libraries(rovlab_jobs PUBLIC rovlab_cli rovlab_storage PRIVATE rovlab_options)
target_sources(rovlab_server PRIVATE src/net/routes_jobs.cpp src/net/routes_batches.cpp)
target_link_libraries(rovlab_server PUBLIC rovlab_jobs)

# ---- issue 5 part B: experiments and participants (SQL in rovlab_storage), the report ----------
target_sources(rovlab_storage PRIVATE src/storage/experiments.cpp)
target_link_libraries(rovlab_storage PUBLIC nlohmann_json::nlohmann_json)
# the report: a pure function of runs and identification results (no SQL, no sockets)
add_library(rovlab_experiments STATIC src/experiments/report.cpp)
target_include_directories(rovlab_experiments PUBLIC include)
target_link_libraries(rovlab_experiments PUBLIC rovlab_storage nlohmann_json::nlohmann_json PRIVATE rovlab_options)
target_sources(rovlab_server PRIVATE src/net/routes_experiments.cpp)
target_link_libraries(rovlab_server PUBLIC rovlab_experiments)

# ---- issue 7: client WebSocket messages parsed by a pure function (fuzzed in tests/fuzz) -------
target_sources(rovlab_server PRIVATE src/live/messages.cpp)
