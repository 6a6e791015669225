// The `mpdm` tool: one binary, git-style subcommands.
#include "command.h"

namespace mpdm::cli {
void RegisterRecordingCommands(Registry& registry);
}  // namespace mpdm::cli

int main(int argc, char** argv) {
  mpdm::cli::Registry registry;
  mpdm::cli::RegisterRecordingCommands(registry);
  return registry.Run(argc, argv);
}
