# cli: the `mpdm` tool. Each subcommand group lives in its own *_command.cc and registers itself
# from main.cc; the framework (argument parsing, --help, errors, progress) is command.h.
add_library(mpdm_cli_framework command.cc progress.cc)
target_include_directories(mpdm_cli_framework PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(mpdm_cli_framework PUBLIC nlohmann_json::nlohmann_json PRIVATE mpdm_warnings)

add_executable(mpdm main.cc recording_command.cc generate_command.cc calibrate_command.cc
  dataset_command.cc train_command.cc)
target_link_libraries(mpdm PRIVATE mpdm_cli_framework mpdm::common mpdm::traffic mpdm::prediction mpdm_warnings)

mpdm_add_test(cli_framework_test SOURCES command_test.cc DEPS mpdm_cli_framework)
