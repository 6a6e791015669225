#include "plan_options.h"

#include <filesystem>
#include <string>
#include <vector>

#include "mpdm/common/data_files.h"

namespace mpdm::cli {

void AddPlannerOptions(std::vector<OptionSpec>& options) {
  options.push_back({.name = "--predictor",
                     .value_name = "NAME|FILE",
                     .help = "behaviour predictor: vbin, vlstm, slstm, clstm, simp (bundled "
                             "models), cv (constant velocity), or a .safetensors file",
                     .default_value = "vbin"});
  options.push_back(
      {.name = "--config",
       .value_name = "FILE.json",
       .help = "planner configuration (default: built in, = planner/data/planner.json)"});
  options.push_back(
      {.name = "--scenarios", .value_name = "N", .help = "max neighbour scenarios per cycle"});
  options.push_back({.name = "--threads", .value_name = "N", .help = "rollout threads"});
  options.push_back(
      {.name = "--planner-seed", .value_name = "S", .help = "scenario sampling seed"});
}

PlannerConfig PlannerConfigFromArgs(const ParsedArgs& args) {
  PlannerConfig config =
      args.Has("--config") ? LoadPlannerConfig(args.Get("--config")) : PlannerConfig{};
  if (args.Has("--scenarios")) config.max_scenarios = static_cast<int>(args.GetInt("--scenarios"));
  if (args.Has("--threads")) config.threads = static_cast<int>(args.GetInt("--threads"));
  if (args.Has("--planner-seed"))
    config.seed = static_cast<std::uint64_t>(args.GetInt("--planner-seed"));
  try {
    Validate(config);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  return config;
}

std::string ResolvePredictor(const std::string& name) {
  if (name == "cv" || name.find('/') != std::string::npos || name.ends_with(".safetensors")) {
    return name;
  }
  // $MPDM_MODELS_DIR, then the source tree this binary was built from, then an installed
  // layout (<prefix>/bin/mpdm beside <prefix>/share/vbin_mpdm/models).
  const std::vector<std::filesystem::path> dirs =
      DataDirectories("MPDM_MODELS_DIR", MPDM_MODELS_DIR, "models");
  const std::string file = name + ".safetensors";
  if (const auto found = FindDataFile(dirs, file)) return found->string();
  throw UsageError("unknown predictor '" + name + "': none of " + CandidateList(dirs, file) +
                   " exists (give cv, a bundled model name or a .safetensors file)");
}

}  // namespace mpdm::cli
