# calibration: the driver population of traffic/ fitted to real data (Ceres) and generated traffic
# validated against it. Fits (fits.cc), data reading (car_following_data.cc, data_sources.cc: the
# files are named in data/sources.json), the whole run (calibration.cc), validation
# (validation.cc) and the report (report.cc) are separate. `mpdm calibrate` runs it.
find_package(Ceres REQUIRED)

mpdm_add_library(calibration
  SOURCES
    src/car_following_data.cc
    src/data_sources.cc
    src/fits.cc
    src/lane_choice.cc
    src/recorded_traffic.cc
    src/calibration.cc
    src/highd_calibration.cc
    src/validation.cc
    src/report.cc
  DEPS mpdm::traffic mpdm::common nlohmann_json::nlohmann_json
  PRIVATE_DEPS Ceres::ceres)
# The sources file of the source tree (what `mpdm calibrate` reads unless given --sources).
target_compile_definitions(mpdm_calibration PRIVATE
  MPDM_CALIBRATION_SOURCES_FILE="${CMAKE_CURRENT_SOURCE_DIR}/data/sources.json")

mpdm_add_test(calibration_test
  SOURCES src/car_following_data_test.cc src/fits_test.cc src/lane_choice_test.cc src/data_sources_test.cc
          src/recorded_traffic_test.cc src/highd_calibration_test.cc
          src/validation_test.cc
  DEPS mpdm::calibration)
