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

if(TARGET mpdm_evaluation)
  mpdm_add_test(closed_loop_integration_test
    SOURCES closed_loop_integration_test.cc
    DEPS mpdm::evaluation mpdm_test_support
    LABELS integration)
endif()

mpdm_add_test(calibration_integration_test
  SOURCES calibration_integration_test.cc
  DEPS mpdm::traffic mpdm_test_support
  LABELS integration)
