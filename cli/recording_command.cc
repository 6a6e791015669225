#include "command.h"
namespace mpdm::cli {
void RegisterRecordingCommands(Registry&) {}
}
