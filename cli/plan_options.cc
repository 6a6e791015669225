#include "plan_options.h"

#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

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
  std::vector<std::filesystem::path> dirs;
  if (const char* env = std::getenv("MPDM_MODELS_DIR")) dirs.emplace_back(env);
  dirs.emplace_back(MPDM_MODELS_DIR);
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) dirs.push_back(exe.parent_path().parent_path() / "share" / "vbin_mpdm" / "models");
  std::string tried;
  for (const std::filesystem::path& dir : dirs) {
    const std::filesystem::path file = dir / (name + ".safetensors");
    if (std::filesystem::exists(file)) return file.string();
    tried += (tried.empty() ? "" : ", ") + file.string();
  }
  throw UsageError("unknown predictor '" + name + "': none of " + tried +
                   " exists (give cv, a bundled model name or a .safetensors file)");
}

}  // namespace mpdm::cli
