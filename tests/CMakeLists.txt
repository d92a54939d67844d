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
  # identification tests (issue 3) go here
  # server integration tests (issue 4) go here
endif()

if(ROVLAB_BUILD_BENCH)
  add_subdirectory(bench)
endif()
