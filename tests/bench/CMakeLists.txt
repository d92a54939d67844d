find_package(benchmark REQUIRED)

# core benchmarks: plant derivative, control step, a 300 s paper scenario, allocation-free steps
add_executable(core_bench core_bench.cpp)
target_link_libraries(core_bench PRIVATE rovlab_core rovlab_io benchmark::benchmark rovlab_options)

# identification benchmarks (issue 3): time domain (linear, nonlinear plant), frequency domain
add_executable(ident_bench ident_bench.cpp)
target_link_libraries(ident_bench PRIVATE rovlab_core rovlab_io benchmark::benchmark rovlab_options)
