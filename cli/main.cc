// The `mpdm` tool: one binary, git-style subcommands.
#include "command.h"

namespace mpdm::cli {
void RegisterRecordingCommands(Registry& registry);
void RegisterGenerateCommand(Registry& registry);
void RegisterCalibrateCommand(Registry& registry);
void RegisterDatasetCommands(Registry& registry);
void RegisterTrainCommands(Registry& registry);
}  // namespace mpdm::cli

int main(int argc, char** argv) {
  mpdm::cli::Registry registry;
  mpdm::cli::RegisterRecordingCommands(registry);
  mpdm::cli::RegisterGenerateCommand(registry);
  mpdm::cli::RegisterCalibrateCommand(registry);
  mpdm::cli::RegisterDatasetCommands(registry);
  mpdm::cli::RegisterTrainCommands(registry);
  return registry.Run(argc, argv);
}
