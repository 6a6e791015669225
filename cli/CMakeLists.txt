# cli: the `mpdm` tool. Each subcommand group lives in its own *_command.cc and registers itself
# from main.cc; the framework (argument parsing, --help, errors, progress) is command.h.
add_library(mpdm_cli_framework command.cc progress.cc)
target_include_directories(mpdm_cli_framework PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(mpdm_cli_framework PUBLIC nlohmann_json::nlohmann_json PRIVATE mpdm_warnings)

add_executable(mpdm main.cc recording_command.cc generate_command.cc calibrate_command.cc
  dataset_command.cc train_command.cc behavior_plots.cc)
target_link_libraries(mpdm PRIVATE mpdm_cli_framework mpdm::common mpdm::viz mpdm::traffic
  mpdm::calibration
  mpdm::prediction mpdm_warnings)

# Subcommand groups of optional modules: each module that exists adds its command file and a
# MPDM_HAVE_<FILE> definition that main.cc registers it by.
foreach(group IN ITEMS "planner:plan_command.cc" "closed_loop:closed_loop_command.cc"
                       "dds_sources:node_command.cc" "closed_loop:demo_command.cc")
  string(REPLACE ":" ";" parts "${group}")
  list(GET parts 0 module)
  list(GET parts 1 file)
  if(TARGET mpdm_${module} AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${file})
    string(REPLACE ".cc" "" stem ${file})
    string(TOUPPER ${stem} stem_upper)
    target_sources(mpdm PRIVATE ${file})
    target_link_libraries(mpdm PRIVATE mpdm::${module})
    target_compile_definitions(mpdm PRIVATE MPDM_HAVE_${stem_upper})
  endif()
endforeach()
if(TARGET mpdm_planner)
  # The planning scenes of `mpdm plan` (files and recording frames in, decisions out as JSON).
  add_library(mpdm_scene_io STATIC scene_io.cc)
  target_link_libraries(mpdm_scene_io PUBLIC mpdm::planner nlohmann_json::nlohmann_json
                                      PRIVATE mpdm_warnings)
  target_link_libraries(mpdm PRIVATE mpdm_scene_io)
  # Hostile scene files of `mpdm plan` (scripts/fuzz.sh).
  if(MPDM_BUILD_FUZZERS)
    target_compile_options(mpdm_scene_io PRIVATE -fsanitize=fuzzer-no-link,address,undefined)
  endif()
  mpdm_add_fuzzer(scene_json_fuzzer SOURCES scene_fuzzer.cc DEPS mpdm_scene_io)
endif()
if(TARGET mpdm_closed_loop AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/demo_command.cc)
  # The drawing of the demos (frames, timeline, summary), a library so that it is unit-tested.
  add_library(mpdm_demo_render STATIC demo_render.cc)
  target_link_libraries(mpdm_demo_render PUBLIC mpdm::closed_loop mpdm::viz PRIVATE mpdm_warnings)
  target_link_libraries(mpdm PRIVATE mpdm_demo_render)
  mpdm_add_test(demo_render_test SOURCES demo_render_test.cc DEPS mpdm_demo_render)
endif()
if(TARGET mpdm_planner)
  # The planner options shared by plan, closed-loop and the demos.
  target_sources(mpdm PRIVATE plan_options.cc)
  target_compile_definitions(mpdm PRIVATE MPDM_MODELS_DIR="${PROJECT_SOURCE_DIR}/models")
endif()

mpdm_add_test(cli_framework_test SOURCES command_test.cc DEPS mpdm_cli_framework)

# The validation figure of `mpdm calibrate`, a library so that it is unit-tested.
add_library(mpdm_calibration_plots STATIC calibration_plots.cc)
target_include_directories(mpdm_calibration_plots PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(mpdm_calibration_plots PUBLIC mpdm::calibration mpdm::viz
  PRIVATE mpdm_warnings)
target_link_libraries(mpdm PRIVATE mpdm_calibration_plots)
mpdm_add_test(calibration_plots_test SOURCES calibration_plots_test.cc DEPS mpdm_calibration_plots)
