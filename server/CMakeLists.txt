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
