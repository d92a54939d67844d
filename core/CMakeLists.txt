# rovlab_core: pure computation (no sockets, threads, files or clocks).
add_library(rovlab_core STATIC
  src/kinematics.cpp
  src/vehicle.cpp
  src/disturbance.cpp
  src/controller.cpp
  src/error_model.cpp
  src/mission.cpp
  src/operator.cpp
  src/simulation.cpp
)
target_include_directories(rovlab_core PUBLIC include)
target_link_libraries(rovlab_core PUBLIC Eigen3::Eigen PRIVATE rovlab_options)

# identification (issue 3): output error with NLopt, spectra with Eigen's FFT module
target_sources(rovlab_core PRIVATE
  src/ident/run.cpp
  src/ident/loop.cpp
  src/ident/optimize.cpp
  src/ident/equation_error.cpp
  src/ident/time_domain.cpp
  src/ident/time_domain_stages.cpp
  src/ident/time_domain_noise.cpp
  src/ident/frequency_domain.cpp
  src/ident/identify.cpp
  src/ident/manual_control.cpp
  src/ident/forcing.cpp
)
target_link_libraries(rovlab_core PRIVATE NLopt::nlopt)
