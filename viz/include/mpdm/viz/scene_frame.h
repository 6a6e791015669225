#pragma once
// Bird's-eye frames of highway scenes: what one frame shows, as plain data in world metres, and
// the renderer that draws it through a camera window. World frame: x forward along the road, y to
// the LEFT; on the image x runs to the right and the left lanes are up. The window's two axes are
// scaled independently (typically 6 px/m along the road and 10 px/m across it) because a 200 m
// stretch of a 4-lane road is 10 times longer than wide; boxes, headings and arrows are drawn in
// that stretched view, which exaggerates lateral motion as intended.

#include <array>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "mpdm/viz/image.h"

namespace mpdm::viz {

enum class LineStyle { kSolid, kDashed };  // road edges solid, lane dividers dashed

struct LaneLine {
  std::vector<Eigen::Vector2d> points{};  // m, world; drawn as given (>= 2 points to show)
  LineStyle style = LineStyle::kSolid;
};

// kGhost: where another run put the same vehicle (a comparison), drawn translucent.
enum class VehicleRole { kEgo, kOther, kHighlighted, kGhost };

inline constexpr Color kEgoColor{214, 39, 40, 255};            // red
inline constexpr Color kOtherColor{110, 130, 155, 255};        // slate grey-blue
inline constexpr Color kHighlightedColor{148, 103, 189, 255};  // purple
inline constexpr Color kGhostColor{214, 39, 40, 90};           // the ego's red, translucent
inline constexpr Color kRoadColor{236, 236, 236, 255};         // the frame's background
inline constexpr Color kLaneLineColor{90, 90, 90, 255};
inline constexpr Color kPlanColor{31, 119, 180, 255};

struct VehicleBox {
  double x = 0, y = 0;               // m, centre of the box
  double heading = 0;                // rad, 0 along +x, positive to the left
  double length = 4.5, width = 1.8;  // m, > 0
  VehicleRole role = VehicleRole::kOther;
  std::string label{};  // drawn just above the box ("" = none)
  // P(LK), P(LCL), P(LCR): three arrows from the front (ahead, ahead-left, ahead-right), each
  // with opacity = its likelihood in BehaviorColor. Values are clamped to [0, 1].
  std::optional<std::array<double, 3>> behavior{};
  // A ground-truth marker: a ring around the box and this tag above it (e.g. "LC now").
  std::optional<std::string> ground_truth{};
};

struct SceneFrame {
  std::vector<LaneLine> lane_lines{};
  std::vector<VehicleBox> vehicles{};
  std::vector<Eigen::Vector2d> ego_plan{};  // m, the chosen trajectory (drawn bold)
  std::vector<std::vector<Eigen::Vector2d>> alternatives{};  // other candidates (drawn faint)
  std::vector<std::string> info{};  // lines of the info panel (time, decision, speed, ...)
};

struct ViewOptions {
  Eigen::Vector2d center{0, 0};  // m, world point at the image centre (e.g. the ego)
  double window_length = 200;    // m along x shown over the image width, > 0
  double window_width = 30;      // m along y shown over the image height, > 0
  int width_px = 1200, height_px = 300;
  bool draw_info_panel = true;  // top-left box with SceneFrame::info (if any)
};

// Draws the frame: road background, lane lines, alternatives, plan, vehicles (others first, ego
// last), arrows, markers, labels, info panel. Things outside the window are clipped away.
// Throws std::invalid_argument naming the field for non-positive window or box sizes, a size
// outside Image's limits, or non-finite vehicle poses.
Image RenderSceneFrame(const SceneFrame& frame, const ViewOptions& view);

}  // namespace mpdm::viz
