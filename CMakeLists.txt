cmake_minimum_required(VERSION 3.25)
project(flexdem VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(FLEXDEM_WERROR "Treat warnings as errors" OFF)
option(FLEXDEM_NATIVE "Compile for the build machine's CPU (-march=native)" ON)
option(FLEXDEM_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(FLEXDEM_TESTS "Build the tests" ON)
option(FLEXDEM_BENCH "Build the benchmarks" ON)
option(FLEXDEM_FUZZ "Build the libFuzzer targets in fuzz/ (clang only; preset fuzz)" OFF)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(tomlplusplus REQUIRED)
find_package(CLI11 REQUIRED)
find_package(fmt REQUIRED)
find_package(Threads REQUIRED)
# PETSc (Debian's petsc-dev, built on OpenMPI) for the quasi-static solver's sparse solves on one
# or many processes (src/quasi_static/). Only its include directories and libraries are taken from
# pkg-config: its other flags (_FORTIFY_SOURCE) would break the debug and sanitizer builds.
find_package(PkgConfig REQUIRED)
pkg_check_modules(PETSC REQUIRED PETSc)
set(MPI_CXX_SKIP_MPICXX ON)  # the C interface only; the C++ bindings are deprecated
find_package(MPI REQUIRED COMPONENTS CXX)

add_library(flexdem_options INTERFACE)
# -fno-math-errno lets sqrt compile to one instruction so the law loops vectorise; it does not
# change any result (errno is never read).
target_compile_options(flexdem_options INTERFACE -fno-math-errno)
# Threads come from the engine's own team (core/parallel.hpp), which hands fixed blocks to the
# threads that are running and sleeps instead of spinning; OpenMP is used for its `simd` loops only.
target_compile_options(flexdem_options INTERFACE -fopenmp-simd)
target_compile_options(flexdem_options INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
  -Wno-sign-conversion)
if(FLEXDEM_WERROR)
  target_compile_options(flexdem_options INTERFACE -Werror)
endif()
if(FLEXDEM_NATIVE)
  # 512-bit vectors where the CPU has them: the bond loop runs ~13% faster than with 256-bit
  # (bench/README.md); on CPUs without AVX-512 the preference has no effect.
  target_compile_options(flexdem_options INTERFACE -march=native -mprefer-vector-width=512)
endif()
# No -ffast-math and no FMA contraction: + - * / and sqrt are then correctly rounded IEEE operations,
# so the results are the same whatever instruction set -march selects. With contraction (GCC's
# default for C++), the choice of fused multiply-adds followed each CPU's tuning: the engine
# benchmark ended with different state hashes on two AVX-512 CPUs, and on CPUs without FMA.
# Without it the hash is the same for -march=native, x86-64-v3 and x86-64-v2, and the engine is
# as fast (bench/README.md, "Machine independence"). Transcendental functions come from
# core/portable_math.hpp, not libm, whose results depend on the CPU too.
# Determinism across thread counts comes from fixed work blocks (ARCHITECTURE.md, "Determinism").
target_compile_options(flexdem_options INTERFACE -ffp-contract=off)
if(FLEXDEM_SANITIZE)
  target_compile_options(flexdem_options INTERFACE -fsanitize=address,undefined
    -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  target_link_options(flexdem_options INTERFACE -fsanitize=address,undefined)
endif()

if(FLEXDEM_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "FLEXDEM_FUZZ needs clang (cmake --preset fuzz)")
  endif()
  # Coverage instrumentation for libFuzzer plus the sanitizers on everything linked in; the
  # checkpoint reader skips its checksums (FUZZING_BUILD_MODE_...) so the fuzzer can reach the
  # parsing behind them.
  target_compile_options(flexdem_options INTERFACE -fsanitize=fuzzer-no-link,address,undefined
    -fno-omit-frame-pointer -fno-sanitize-recover=undefined
    -DFUZZING_BUILD_MODE_UNSAFE_FOR_PRODUCTION)
  target_link_options(flexdem_options INTERFACE -fsanitize=address,undefined)
endif()

# Version and git commit, regenerated at every build so a run always records the commit it ran.
add_custom_target(flexdem_version_gen
  COMMAND ${CMAKE_COMMAND} -DSRC=${CMAKE_SOURCE_DIR} -DOUT=${CMAKE_BINARY_DIR}/generated/version.cpp
          -DVERSION=${PROJECT_VERSION} -P ${CMAKE_SOURCE_DIR}/cmake/version.cmake
  BYPRODUCTS ${CMAKE_BINARY_DIR}/generated/version.cpp)

file(GLOB_RECURSE FLEXDEM_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/src/*.cpp)
set(FLEXDEM_SOURCE_EXCLUDE "" CACHE STRING "Regex of sources and tests to leave out (development only)")
if(FLEXDEM_SOURCE_EXCLUDE)
  list(FILTER FLEXDEM_SOURCES EXCLUDE REGEX "${FLEXDEM_SOURCE_EXCLUDE}")
endif()
add_library(flexdem_lib STATIC ${FLEXDEM_SOURCES} ${CMAKE_BINARY_DIR}/generated/version.cpp)
add_dependencies(flexdem_lib flexdem_version_gen)
target_include_directories(flexdem_lib PUBLIC ${CMAKE_SOURCE_DIR}/src)
target_link_libraries(flexdem_lib PUBLIC flexdem_options Eigen3::Eigen tomlplusplus::tomlplusplus
  CLI11::CLI11 fmt::fmt Threads::Threads MPI::MPI_CXX)
target_include_directories(flexdem_lib SYSTEM PUBLIC ${PETSC_INCLUDE_DIRS})
target_link_directories(flexdem_lib PUBLIC ${PETSC_LIBRARY_DIRS})
target_link_libraries(flexdem_lib PUBLIC ${PETSC_LIBRARIES})
target_compile_definitions(flexdem_lib PUBLIC FLEXDEM_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

file(GLOB FLEXDEM_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/bench/*.cpp)
add_executable(flexdem apps/flexdem/main.cpp ${FLEXDEM_BENCH_SOURCES})
target_include_directories(flexdem PRIVATE ${CMAKE_SOURCE_DIR}/bench)
target_link_libraries(flexdem PRIVATE flexdem_lib)

if(FLEXDEM_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(FLEXDEM_FUZZ)
  add_subdirectory(fuzz)
endif()
