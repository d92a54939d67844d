find_package(benchmark REQUIRED)

# core benchmarks: plant derivative, control step, a 300 s paper scenario, allocation-free steps
add_executable(core_bench core_bench.cpp)
target_link_libraries(core_bench PRIVATE rovlab_core rovlab_io benchmark::benchmark rovlab_options)

# identification benchmarks (issue 3): time domain (linear, nonlinear plant), frequency domain
add_executable(ident_bench ident_bench.cpp)
target_link_libraries(ident_bench PRIVATE rovlab_core rovlab_io benchmark::benchmark rovlab_options)
# the manual-control case builds its forced run with the test's helpers (manual_control_util.hpp)
target_include_directories(ident_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests/core)

# load benchmark of live sessions (issue 4): starts `rovlab serve` itself; see server/README.md
add_executable(load_bench load_bench.cpp)
target_link_libraries(load_bench PRIVATE rovlab_test_client rovlab_options)
target_compile_definitions(load_bench PRIVATE ROVLAB_BINARY_DIR="${PROJECT_BINARY_DIR}")
add_dependencies(load_bench rovlab)

# job throughput (issue 5): starts `rovlab serve --workers N` itself; see server/README.md
add_executable(jobs_bench jobs_bench.cpp)
target_link_libraries(jobs_bench PRIVATE rovlab_test_client rovlab_storage rovlab_io rovlab_options)
add_dependencies(jobs_bench rovlab)

# the job queue's claims under contention (issue 16): SQLite, or PostgreSQL with --postgres BASE
add_executable(claims_bench claims_bench.cpp)
target_link_libraries(claims_bench PRIVATE rovlab_storage rovlab_options)
