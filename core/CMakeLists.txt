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
