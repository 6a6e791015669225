cmake_minimum_required(VERSION 3.25)
project(vbin_mpdm VERSION 0.1.0 LANGUAGES C CXX)  # C: idlc emits C for msgs/

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)

option(MPDM_WERROR "Treat warnings as errors (CI)" OFF)
option(MPDM_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(MPDM_BUILD_BENCHMARKS "Build Google Benchmark targets" ON)
option(MPDM_BUILD_FUZZERS "Build libFuzzer targets (needs clang)" OFF)
set(MPDM_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH
    "Directory with the real NGSIM pieces used by integration tests")

list(APPEND CMAKE_MODULE_PATH ${PROJECT_SOURCE_DIR}/cmake)
include(MpdmBuild)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(OmplLib REQUIRED)
find_package(GTest REQUIRED)
if(MPDM_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()
enable_testing()

# Modules in dependency order: each may use only those listed above it.
#   common       geometry, lanes, NGSIM recordings (data in)
#   forward_sim  closed-loop stepping of vehicles on lanes, collisions, TTC
#   policies     drivers: IDM, pure pursuit, lane changes (OMPL), MOBIL
#   traffic      calibrated traffic generator (scenarios, human drivers), calibration (Ceres)
#   prediction   behaviour dataset, VBIN and baselines, training and evaluation
#   (later)      planner, msgs
#   cli          the `mpdm` command-line tool (top of the flow)
add_subdirectory(common)
add_subdirectory(forward_sim)
add_subdirectory(policies)
add_subdirectory(traffic)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/prediction/CMakeLists.txt)
  add_subdirectory(prediction)
endif()
add_subdirectory(cli)
add_subdirectory(tests)
