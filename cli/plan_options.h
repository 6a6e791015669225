#pragma once
// The planner options shared by `mpdm plan`, `mpdm closed-loop` and the demos: --predictor,
// --config, --threads, --scenarios, --seed on top of a PlannerConfig.
#include <vector>

#include "command.h"
#include "mpdm/planner/config.h"

namespace mpdm::cli {

// Appends the shared options to a command's option list.
void AddPlannerOptions(std::vector<OptionSpec>& options);
// The configuration the options select (a --config file, then the individual overrides).
PlannerConfig PlannerConfigFromArgs(const ParsedArgs& args);
// The bundled model file for a predictor name: "vbin" -> vbin.safetensors in $MPDM_MODELS_DIR,
// the source tree's models/, or the installed share/vbin_mpdm/models; "cv" stays "cv", a path
// stays a path. UsageError listing the places tried when none has it.
std::string ResolvePredictor(const std::string& name);

}  // namespace mpdm::cli
