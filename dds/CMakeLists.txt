# dds: the planner as a DDS service (Cyclone DDS C API): a typed RAII layer, the conversions
# between messages and planner structs, and the planner, replay and simulator nodes.
# docs/dds.md: topics, QoS, the loopback configuration, fault behaviour, latency.
if(NOT TARGET mpdm_planner)
  message(STATUS "dds/: skipped until the planner library (mpdm_planner) exists")
  return()
endif()
find_package(CycloneDDS REQUIRED)

mpdm_add_library(dds
  SOURCES src/entities.cc src/topics.cc src/convert.cc src/tracker.cc src/node_base.cc
          src/planner_node.cc src/replay_node.cc src/sim_node.cc
  DEPS mpdm::msgs mpdm::planner mpdm::evaluation CycloneDDS::ddsc)
# The shipped loopback configuration: found in the source tree, or installed in
# share/vbin_mpdm/dds (top-level CMakeLists.txt).
target_compile_definitions(mpdm_dds PRIVATE MPDM_DDS_CONFIG_DIR="${CMAKE_CURRENT_SOURCE_DIR}/config")

mpdm_add_test(dds_test
  SOURCES src/entities_test.cc src/convert_test.cc src/tracker_test.cc
  DEPS mpdm::dds
  LABELS dds)
target_compile_definitions(dds_test PRIVATE MPDM_DDS_CONFIG_DIR="${CMAKE_CURRENT_SOURCE_DIR}/config")

# Fault tests on the real `mpdm` binary (built in cli/, after this folder).
mpdm_add_test(dds_node_test
  SOURCES src/node_process_test.cc
  DEPS mpdm::dds
  LABELS dds)
add_dependencies(dds_node_test mpdm)
target_compile_definitions(dds_node_test PRIVATE MPDM_BINARY="$<TARGET_FILE:mpdm>")

# End-to-end latency across processes (a `mpdm node planner` child); docs/dds.md has the figures.
mpdm_add_benchmark(dds_latency_benchmark SOURCES src/latency_benchmark.cc DEPS mpdm::dds)
if(TARGET dds_latency_benchmark)
  add_dependencies(dds_latency_benchmark mpdm)
  target_compile_definitions(dds_latency_benchmark PRIVATE MPDM_BINARY="$<TARGET_FILE:mpdm>")
endif()
