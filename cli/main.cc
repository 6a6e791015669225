// The `mpdm` tool: one binary, git-style subcommands. Command groups of optional modules are
// compiled in when their module is (cli/CMakeLists.txt defines MPDM_HAVE_<FILE>).
#include "command.h"

namespace mpdm::cli {
void RegisterRecordingCommands(Registry& registry);
void RegisterGenerateCommand(Registry& registry);
void RegisterCalibrateCommand(Registry& registry);
void RegisterDatasetCommands(Registry& registry);
void RegisterTrainCommands(Registry& registry);
void RegisterPlanCommand(Registry& registry);
void RegisterClosedLoopCommand(Registry& registry);
void RegisterNodeCommands(Registry& registry);
void RegisterDemoCommands(Registry& registry);
}  // namespace mpdm::cli

int main(int argc, char** argv) {
  mpdm::cli::Registry registry;
  mpdm::cli::RegisterRecordingCommands(registry);
  mpdm::cli::RegisterGenerateCommand(registry);
  mpdm::cli::RegisterCalibrateCommand(registry);
  mpdm::cli::RegisterDatasetCommands(registry);
  mpdm::cli::RegisterTrainCommands(registry);
#ifdef MPDM_HAVE_PLAN_COMMAND
  mpdm::cli::RegisterPlanCommand(registry);
#endif
#ifdef MPDM_HAVE_CLOSED_LOOP_COMMAND
  mpdm::cli::RegisterClosedLoopCommand(registry);
#endif
#ifdef MPDM_HAVE_NODE_COMMAND
  mpdm::cli::RegisterNodeCommands(registry);
#endif
#ifdef MPDM_HAVE_DEMO_COMMAND
  mpdm::cli::RegisterDemoCommands(registry);
#endif
  return registry.Run(argc, argv);
}
