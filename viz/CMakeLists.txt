# viz: drawing with cairo (plots, bird's-eye frames) and GIF animations (giflib). Depends on
# common only; cairo and giflib stay private (no public header includes them).
find_package(PkgConfig REQUIRED)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)
find_package(GIF 5 REQUIRED)  # CMake's FindGIF: GIF::GIF

mpdm_add_library(viz
  SOURCES
    src/image.cc
    src/plot.cc
    src/scene_frame.cc
    src/gif_writer.cc
  DEPS mpdm::common
  PRIVATE_DEPS PkgConfig::CAIRO GIF::GIF)

mpdm_add_test(viz_test
  SOURCES src/plot_test.cc src/scene_frame_test.cc src/gif_writer_test.cc
  DEPS mpdm::viz GIF::GIF)

mpdm_add_benchmark(render_benchmark SOURCES src/render_benchmark.cc DEPS mpdm::viz)
