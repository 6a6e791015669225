# common: geometry, lanes, NGSIM and highD recordings, where shipped data files are found, and
# the worker pool the planner and training share.
# Depends on Eigen, and on zlib for gzip-compressed recordings.
mpdm_add_library(common
  SOURCES
    src/error.cc
    src/piecewise_linear.cc
    src/polyline.cc
    src/road.cc
    src/ngsim_parser.cc
    src/ngsim_writer.cc
    src/smoothing.cc
    src/lane_estimation.cc
    src/recording.cc
    src/highd.cc
    src/highd_writer.cc
    src/text_input.cc
    src/data_files.cc
    src/statistics.cc
    src/worker_pool.cc
  DEPS Eigen3::Eigen
  PRIVATE_DEPS ZLIB::ZLIB Threads::Threads)

mpdm_add_test(common_geometry_test
  SOURCES src/piecewise_linear_test.cc src/polyline_test.cc src/road_test.cc
    src/statistics_test.cc
  DEPS mpdm::common)
mpdm_add_test(common_ngsim_test SOURCES src/ngsim_parser_test.cc DEPS mpdm::common)
mpdm_add_test(common_data_files_test SOURCES src/data_files_test.cc DEPS mpdm::common)
mpdm_add_test(common_worker_pool_test SOURCES src/worker_pool_test.cc DEPS mpdm::common)
mpdm_add_test(common_recording_test
  SOURCES src/smoothing_test.cc src/recording_test.cc
  DEPS mpdm::common)
mpdm_add_test(common_highd_test SOURCES src/highd_test.cc DEPS mpdm::common ZLIB::ZLIB)

mpdm_add_benchmark(ngsim_benchmark SOURCES src/ngsim_benchmark.cc DEPS mpdm::common)
mpdm_add_benchmark(highd_benchmark SOURCES src/highd_benchmark.cc DEPS mpdm::common)

mpdm_add_fuzzer(ngsim_parser_fuzzer SOURCES src/ngsim_parser_fuzzer.cc DEPS mpdm::common)
