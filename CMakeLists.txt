cmake_minimum_required(VERSION 3.25)
project(rovlab VERSION 0.1.0 LANGUAGES CXX)

option(ROVLAB_BUILD_TESTS "Build the GoogleTest suites" ON)
option(ROVLAB_BUILD_BENCH "Build the Google Benchmark targets in tests/bench" ON)
option(ROVLAB_WARNINGS_AS_ERRORS "Treat compiler warnings as errors" OFF)
option(ROVLAB_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(ROVLAB_FUZZ "Build the libFuzzer targets in tests/fuzz (clang; see scripts/fuzz)" OFF)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(NLopt REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(SQLite3 REQUIRED)
# zlib (Debian's zlib1g-dev): gzip of the static files and the deflate of an experiment's export
find_package(ZLIB REQUIRED)
# libpq (Debian's libpq-dev) for the PostgreSQL backend, by its pkg-config file: CMake's
# FindPostgreSQL also wants the server's headers, which libpq-dev does not ship
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBPQ REQUIRED IMPORTED_TARGET libpq)
find_package(Boost 1.74 REQUIRED)
find_package(Threads REQUIRED)

# project-wide warning and sanitizer settings, applied per target through this interface library
add_library(rovlab_options INTERFACE)
target_compile_options(rovlab_options INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  # GCC 12 reports -Wrestrict inside std::string's operator+ at -O2 (GCC bug 105329): a false positive
  target_compile_options(rovlab_options INTERFACE -Wno-restrict)
endif()
if(ROVLAB_WARNINGS_AS_ERRORS)
  target_compile_options(rovlab_options INTERFACE -Werror)
endif()
if(ROVLAB_SANITIZE)
  target_compile_options(rovlab_options INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  target_link_options(rovlab_options INTERFACE -fsanitize=address,undefined)
endif()

add_subdirectory(core)
add_subdirectory(server)

if(ROVLAB_BUILD_TESTS OR ROVLAB_BUILD_BENCH)
  enable_testing()
  add_subdirectory(tests)
endif()
if(ROVLAB_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
