# dds: the planner as a DDS service (Cyclone DDS C API): a typed RAII layer, the conversions
# between messages and planner structs and the planner node (mpdm::dds, which links no
# simulator); the replay and simulator nodes that feed it (mpdm::dds_sources).
# docs/dds.md: topics, QoS, the loopback configuration, fault behaviour, latency.
if(NOT TARGET mpdm_planner)
  message(STATUS "dds/: skipped until the planner library (mpdm_planner) exists")
  return()
endif()
find_package(CycloneDDS REQUIRED)

mpdm_add_library(dds
  SOURCES src/entities.cc src/topics.cc src/convert.cc src/security.cc src/node_base.cc
          src/planner_node.cc src/road_node.cc
  DEPS mpdm::msgs mpdm::planner CycloneDDS::ddsc)
# DDS Security's plugins, loaded by Cyclone with dlopen: Debian keeps them in libddsc0debian's
# private folder, which dlopen does not search, so the full path goes into the participant's QoS
# (security.h). Not found: secure mode says so when asked for.
find_path(MPDM_DDS_SECURITY_PLUGIN_DIR libdds_security_auth.so
  PATHS /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/libddsc0debian
  PATH_SUFFIXES libddsc0debian
  DOC "directory of Cyclone DDS's security plugins (libdds_security_auth.so)")
if(NOT MPDM_DDS_SECURITY_PLUGIN_DIR)
  message(STATUS "dds/: Cyclone DDS security plugins not found: secure mode unavailable")
  set(MPDM_DDS_SECURITY_PLUGIN_DIR "")
endif()
set_property(SOURCE src/security.cc APPEND PROPERTY COMPILE_DEFINITIONS
  MPDM_DDS_SECURITY_PLUGIN_DIR="${MPDM_DDS_SECURITY_PLUGIN_DIR}")
# The sources: a recording replayed, generated traffic in closed loop, and the roads they name.
mpdm_add_library(dds_sources
  SOURCES src/replay_node.cc src/sim_node.cc
  DEPS mpdm::dds
  PRIVATE_DEPS mpdm::closed_loop)
# The shipped loopback configuration: found in the source tree, or installed in
# share/vbin_mpdm/dds (top-level CMakeLists.txt).
target_compile_definitions(mpdm_dds PRIVATE MPDM_DDS_CONFIG_DIR="${CMAKE_CURRENT_SOURCE_DIR}/config")

mpdm_add_test(dds_test
  SOURCES src/entities_test.cc src/convert_test.cc
  DEPS mpdm::dds
  LABELS dds
  RESOURCE_LOCK dds_domains)
target_compile_definitions(dds_test PRIVATE MPDM_DDS_CONFIG_DIR="${CMAKE_CURRENT_SOURCE_DIR}/config")

# Fault tests on the real `mpdm` binary (built in cli/, after this folder).
mpdm_add_test(dds_node_test
  SOURCES src/node_process_test.cc
  DEPS mpdm::dds_sources mpdm::traffic
  LABELS dds
  RESOURCE_LOCK dds_domains)
add_dependencies(dds_node_test mpdm)
target_compile_definitions(dds_node_test PRIVATE MPDM_BINARY="$<TARGET_FILE:mpdm>")

# DDS Security with real processes: a secured planner, this test as its source, and intruders
# (security_probe, a test tool) that try to inject states and read decisions.
add_executable(security_probe src/security_probe.cc)
target_link_libraries(security_probe PRIVATE mpdm::dds_sources nlohmann_json::nlohmann_json
                                             mpdm_warnings)
mpdm_add_test(dds_secure_process_test
  SOURCES src/secure_process_test.cc
  DEPS mpdm::dds mpdm::traffic
  LABELS dds
  RESOURCE_LOCK dds_domains)
add_dependencies(dds_secure_process_test mpdm security_probe)
target_compile_definitions(dds_secure_process_test PRIVATE
  MPDM_BINARY="$<TARGET_FILE:mpdm>" SECURITY_PROBE="$<TARGET_FILE:security_probe>"
  MPDM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  MPDM_DDS_SECURITY_PLUGIN_DIR="${MPDM_DDS_SECURITY_PLUGIN_DIR}")

# End-to-end latency across processes (a `mpdm node planner` child); docs/dds.md has the figures.
mpdm_add_benchmark(dds_latency_benchmark SOURCES src/latency_benchmark.cc DEPS mpdm::dds_sources)
if(TARGET dds_latency_benchmark)
  add_dependencies(dds_latency_benchmark mpdm)
  target_compile_definitions(dds_latency_benchmark PRIVATE MPDM_BINARY="$<TARGET_FILE:mpdm>")
endif()

# The soak: the planner node for a long time under restarts, bursts of malformed samples, a fast
# source and a blinking vehicle (scripts/dds_soak.sh; docs/dds.md).
if(MPDM_BUILD_BENCHMARKS)
  add_executable(dds_soak src/soak.cc)
  target_link_libraries(dds_soak PRIVATE mpdm::dds_sources nlohmann_json::nlohmann_json
                                         mpdm_warnings)
  set_target_properties(dds_soak PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
  add_dependencies(dds_soak mpdm)
  target_compile_definitions(dds_soak PRIVATE MPDM_BINARY="$<TARGET_FILE:mpdm>")
endif()

# Hostile input messages through the planner node's path, and decision messages (scripts/fuzz.sh).
mpdm_add_fuzzer(dds_message_fuzzer SOURCES src/message_fuzzer.cc DEPS mpdm::dds)
