// libFuzzer target for the scene files of `mpdm plan`: any text must be refused with a FileError
// naming the file, or give a scene that the planner either plans on or refuses with
// PlanningInputError (a NaN, a vehicle off the road, duplicate ids). Anything else (another
// exception, a crash, a sanitizer report) is a bug. Scenes that name a recording are parsed up to
// there and not loaded: a fuzzed path could name any file (even /dev/zero).
#include <cstddef>
#include <cstdint>
#include <string_view>

#include <nlohmann/json.hpp>

#include "mpdm/common/error.h"
#include "mpdm/planner/planner.h"
#include "mpdm/prediction/behavior_predictor.h"
#include "scene_io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (!j.is_discarded() && j.is_object() && j.contains("recording")) return 0;
  mpdm::cli::PlanningScene scene;
  try {
    scene = mpdm::cli::ParsePlanningScene(text, "fuzz-scene.json");
  } catch (const mpdm::InputError&) {
    return 0;
  }
  static mpdm::MpdmPlanner planner(mpdm::PlannerConfig{}, mpdm::MakeConstantVelocityPredictor());
  planner.Init(scene.road.get());
  try {
    planner.RunOnce(scene.input);
  } catch (const mpdm::PlanningInputError&) {
  }
  return 0;
}
