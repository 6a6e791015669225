# Integration tests: real data in MPDM_DATA_DIR (../shared/data by default) and the `mpdm` binary.
# Unit tests live beside the code they test (<module>/src/x_test.cc).
add_library(mpdm_test_support INTERFACE)
target_include_directories(mpdm_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})

mpdm_add_test(recording_integration_test
  SOURCES recording_integration_test.cc
  DEPS mpdm::common mpdm_test_support
  LABELS integration)

if(TARGET mpdm_prediction)
  mpdm_add_test(dataset_integration_test
    SOURCES dataset_integration_test.cc
    DEPS mpdm::prediction mpdm_test_support
    LABELS integration)
endif()

if(TARGET mpdm_closed_loop)
  # About 350 s under the sanitizers, 5 s in Release: make asan-test leaves it out by name
  # (gtest_discover_tests cannot give a test two labels).
  mpdm_add_test(closed_loop_integration_test
    SOURCES closed_loop_integration_test.cc
    DEPS mpdm::closed_loop mpdm_test_support
    LABELS integration)
  # The campaign script's GNU parallel sharding (skipped without highD data or GNU parallel).
  add_test(NAME highd_closed_loop_shards_test
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/highd_closed_loop_shards_test.sh ${CMAKE_BINARY_DIR}
            ${PROJECT_SOURCE_DIR})
  set_tests_properties(highd_closed_loop_shards_test PROPERTIES
    ENVIRONMENT "MPDM_DATA_DIR=${MPDM_DATA_DIR}" SKIP_RETURN_CODE 77 LABELS "integration;slow"
    TIMEOUT 600)
endif()

mpdm_add_test(calibration_integration_test
  SOURCES calibration_integration_test.cc
  DEPS mpdm::calibration mpdm_test_support
  LABELS integration)
