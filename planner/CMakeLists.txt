# planner: MPDM seeded by behaviour prediction (the decision layer an AV stack links).
mpdm_add_library(planner
  SOURCES src/config.cc src/reward.cc src/scenario_sampler.cc src/planner.cc
          src/tracker.cc src/ego_loop.cc
  DEPS mpdm::policies mpdm::prediction nlohmann_json::nlohmann_json)

mpdm_add_test(planner_test
  SOURCES src/config_test.cc src/reward_test.cc src/scenario_sampler_test.cc
          src/planner_test.cc src/tracker_test.cc
          src/ego_loop_test.cc src/planner_property_test.cc
  DEPS mpdm::planner)
target_include_directories(planner_test PRIVATE src)
target_compile_definitions(planner_test PRIVATE
  MPDM_PLANNER_CONFIG_FILE="${CMAKE_CURRENT_SOURCE_DIR}/data/planner.json"
  MPDM_PLANNER_HORIZON6_FILE="${CMAKE_CURRENT_SOURCE_DIR}/data/planner-horizon6.json")

mpdm_add_benchmark(planner_benchmark SOURCES src/planner_benchmark.cc DEPS mpdm::planner)
if(TARGET planner_benchmark)
  target_include_directories(planner_benchmark PRIVATE src)
  target_compile_definitions(planner_benchmark PRIVATE MPDM_MODELS_DIR="${PROJECT_SOURCE_DIR}/models")
endif()

# Hostile planner configuration JSON (--config): refused by name or valid, and a valid one
# round-trips (scripts/fuzz.sh).
mpdm_add_fuzzer(planner_config_fuzzer SOURCES src/config_fuzzer.cc DEPS mpdm::planner)
