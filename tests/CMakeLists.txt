find_package(GTest REQUIRED)
include(GoogleTest)

# rovlab_test(NAME SOURCE LIBS...): one test executable per source file, registered with ctest.
# Tests mirror sources: tests/core/vehicle_test.cpp tests core/src/vehicle.cpp, and so on.
function(rovlab_test name source)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE ${ARGN} GTest::gtest GTest::gtest_main rovlab_options)
  target_compile_definitions(${name} PRIVATE
    ROVLAB_SOURCE_DIR="${PROJECT_SOURCE_DIR}" ROVLAB_BINARY_DIR="${PROJECT_BINARY_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "${ROVLAB_TEST_LABEL}")
endfunction()

if(ROVLAB_BUILD_TESTS)
  set(ROVLAB_TEST_LABEL unit)
  rovlab_test(kinematics_test core/kinematics_test.cpp rovlab_core)
  rovlab_test(vehicle_test core/vehicle_test.cpp rovlab_core rovlab_io)
  rovlab_test(disturbance_test core/disturbance_test.cpp rovlab_core)
  rovlab_test(controller_test core/controller_test.cpp rovlab_core rovlab_io)
  rovlab_test(error_model_test core/error_model_test.cpp rovlab_core rovlab_io)
  rovlab_test(mission_test core/mission_test.cpp rovlab_core)
  rovlab_test(operator_test core/operator_test.cpp rovlab_core rovlab_io)
  rovlab_test(simulation_test core/simulation_test.cpp rovlab_core rovlab_io)
  rovlab_test(documents_test server/documents_test.cpp rovlab_io)
  rovlab_test(run_io_test server/run_io_test.cpp rovlab_io)
  rovlab_test(cli_simulate_test server/cli_simulate_test.cpp rovlab_cli)
  rovlab_test(schema_test server/schema_test.cpp rovlab_io)
  # identification tests (issue 3) go here
  # server integration tests (issue 4) go here
  rovlab_test(storage_test server/storage_test.cpp rovlab_storage SQLite::SQLite3)
  rovlab_test(live_test server/live_test.cpp rovlab_server)
  # a Beast client and the `rovlab serve` child process, built once for the integration tests
  add_library(rovlab_test_client STATIC server/test_client.cpp)
  target_link_libraries(rovlab_test_client PUBLIC rovlab_asio nlohmann_json::nlohmann_json PRIVATE rovlab_options)
  target_compile_definitions(rovlab_test_client PRIVATE ROVLAB_BINARY_DIR="${PROJECT_BINARY_DIR}")
  set(ROVLAB_TEST_LABEL integration)
  rovlab_test(serve_live_test server/serve_live_test.cpp rovlab_test_client)
  rovlab_test(serve_errors_test server/serve_errors_test.cpp rovlab_test_client)
  add_dependencies(serve_live_test rovlab)
  add_dependencies(serve_errors_test rovlab)
  set(ROVLAB_TEST_LABEL unit)
endif()

if(ROVLAB_BUILD_BENCH)
  add_subdirectory(bench)
endif()
