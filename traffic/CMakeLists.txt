# traffic: calibrated highway traffic generation (scenarios, human drivers, NGSIM output). The
# calibration of its driver population against real data is calibration/.

mpdm_add_library(traffic
  SOURCES
    src/driver_population.cc
    src/scenario.cc
    src/human_driver.cc
    src/traffic_simulation.cc
    src/generator.cc
    src/highd_recording.cc
  DEPS mpdm::policies mpdm::common nlohmann_json::nlohmann_json)
# The calibrated populations of the source tree (ScenarioSpec::population names one), for the
# tools and tests built here (not part of the installed interface: an installed consumer passes
# its own file to LoadPopulation).
target_compile_definitions(mpdm_traffic PUBLIC
  $<BUILD_INTERFACE:MPDM_POPULATION_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data">)

mpdm_add_test(traffic_population_test
  SOURCES src/driver_population_test.cc
  DEPS mpdm::traffic)
mpdm_add_test(traffic_generator_test
  SOURCES src/scenario_test.cc src/human_driver_test.cc src/generator_test.cc
    src/highd_recording_test.cc
  DEPS mpdm::traffic)

mpdm_add_benchmark(generator_benchmark SOURCES src/generator_benchmark.cc DEPS mpdm::traffic)
