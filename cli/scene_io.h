#pragma once
// Planning scenes in and decisions out, for the `mpdm plan` tool (not the planner's API): a frame
// of a recording with one of its vehicles playing the ego, a JSON scene file, and a decision as
// JSON.
//
// Scene file (JSON):
//   {"road": {"main_lanes": 3, "length": 2000, "lane_width": 3.66, "curvature": 0},
//    "ego": {"id": 0, "length": 4.5, "width": 1.8,
//            "history": [{"x": 0, "y": -5.49, "heading": 0, "speed": 25, "accel": 0,
//                         "curvature": 0}, ...]},          oldest first, 0.1 s apart
//    "vehicles": [{"id": 1, ...same as ego...}, ...],
//    "route": {"target_lane": 3, "exit_s": 800}, "desired_speed": 29, "stamp": 0}
// or a recording frame: {"recording": "FILE.csv", "frame": 1234, "ego": 56, ...route, speed}.
// Relative recording paths are resolved against the scene file's folder.

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include <nlohmann/json_fwd.hpp>

#include "mpdm/common/recording.h"
#include "mpdm/planner/planner.h"

namespace mpdm::cli {

// A scene with the road it is on (the road must outlive the planner's use of it).
struct PlanningScene {
  std::shared_ptr<const Road> road;
  PlanningInput input;
  std::string description;  // where it came from, for messages
};

// The scene the ego loop's tracker (planner/tracker.h) holds at `frame` when the recording's
// frames up to it are its samples: the vehicle `ego_id` as the ego, the vehicles present at the
// frame within the sensing range, each with up to 2 s of history. Throws InputError naming the
// recording when the ego is absent at the frame.
PlanningInput PlanningInputFromRecording(const Recording& recording, std::int32_t frame,
                                         std::int64_t ego_id);

// Throws FileError naming the scene file on malformed content.
PlanningScene LoadPlanningScene(const std::string& path);
// The same from the file's text; `path` names it in errors and resolves a relative recording.
PlanningScene ParsePlanningScene(std::string_view text, const std::string& path);

nlohmann::json ToJson(const Decision& decision);

}  // namespace mpdm::cli
