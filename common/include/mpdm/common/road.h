#pragma once
// Road geometry: lanes along one reference line. Every lane is described in the reference line's
// Frenet frame (s along the road, d positive to the left): its centre offset d_c(s) and width w(s)
// over the stretch [s_begin, s_end] where it exists. Lanes are numbered as NGSIM numbers them:
// 1 is the leftmost, numbers grow to the right.
//
// A road is built either from a synthetic specification (FromSpec) or estimated from recorded
// trajectories (see lane_estimation.h).

#include <optional>
#include <string>
#include <vector>

#include "mpdm/common/piecewise_linear.h"
#include "mpdm/common/polyline.h"

namespace mpdm {

enum class LaneKind { kMain, kAuxiliary, kOnRamp, kOffRamp };
const char* ToString(LaneKind kind);

struct Lane {
  int id = 0;  // NGSIM lane number, >= 1
  LaneKind kind = LaneKind::kMain;
  double s_begin = 0.0;  // m along the reference line
  double s_end = 0.0;
  PiecewiseLinear centre_offset;  // d of the lane centre (m) as a function of s
  PiecewiseLinear width{3.66};    // m, as a function of s

  bool ExistsAt(double s) const { return s >= s_begin && s <= s_end; }
  double LeftEdge(double s) const { return centre_offset(s) + 0.5 * width(s); }
  double RightEdge(double s) const { return centre_offset(s) - 0.5 * width(s); }
};

// Where a point is on the road.
struct LanePosition {
  int lane_id = 0;
  double s = 0.0;         // along the reference line
  double d = 0.0;         // lateral offset from the reference line
  double d_centre = 0.0;  // lateral offset from the lane centre (positive left)
  double width = 0.0;     // lane width at s
};

// A vehicle's place and motion in the road's frame: the one definition the simulation (World's
// poses) and the prediction's features (ObservedState) share.
struct RoadFrame {
  double s = 0, d = 0;           // Frenet position of the centre on the reference line, m
  double v_long = 0, v_lat = 0;  // velocity along / across the road, m/s
  double heading_rel = 0;        // heading relative to the road direction, rad
  int lane_id = 0;               // lane holding the centre (0: off the lanes)
  // Offset from that lane's centre (positive left) and its width. Off the lanes: against the
  // nearest lane existing at s (a vehicle on the shoulder is so far from the outer lane); with no
  // lane at s, 0 and 3.66.
  double d_centre = 0;
  double lane_width = 3.66;
};

struct SyntheticRoadSpec {
  std::string location = "synthetic";
  int main_lanes = 5;        // >= 1
  double lane_width = 3.66;  // m, > 0
  double length = 640.0;     // m, > 0
  double curvature = 0.0;    // 1/m of the reference line (0: straight; |k| * length < pi)
  // Optional lanes right of the main lanes, each on [s_begin, s_end]; numbered after the main
  // lanes in the order given (US-101: 6 auxiliary, 7 on-ramp, 8 off-ramp).
  struct ExtraLane {
    LaneKind kind = LaneKind::kAuxiliary;
    double s_begin = 0.0;
    double s_end = 0.0;
  };
  std::vector<ExtraLane> extra_lanes;
};

class Road {
 public:
  // Preconditions (std::invalid_argument naming the lane otherwise): lane ids unique and >= 1,
  // s_begin < s_end, widths positive.
  Road(std::string location, Polyline reference, std::vector<Lane> lanes);

  // A straight or constant-curvature road per spec; extra lanes sit right of the last main lane.
  static Road FromSpec(const SyntheticRoadSpec& spec);

  const std::string& location() const { return location_; }
  const Polyline& reference() const { return reference_; }
  const std::vector<Lane>& lanes() const { return lanes_; }  // sorted by id
  // The stretch of road its lanes cover: the least s_begin and the greatest s_end (0, 0 without
  // lanes). Traffic enters at the first and leaves at the second.
  double s_begin() const;
  double s_end() const;
  bool HasLane(int id) const;
  // Throws std::out_of_range("unknown lane N on road LOCATION").
  const Lane& lane(int id) const;
  bool IsMain(int id) const { return HasLane(id) && lane(id).kind == LaneKind::kMain; }

  // Lanes present at s, adjacent in the lateral sense (shared dividing line). nullopt at a road
  // edge or where the neighbour does not exist at s.
  std::optional<int> LeftOf(int lane_id, double s) const;
  std::optional<int> RightOf(int lane_id, double s) const;

  // Lateral offset of the dividing line between lane `left_id` and the lane right of it, at s:
  // the midpoint of the two facing edges.
  double DividingOffset(int left_id, int right_id, double s) const;

  // The lane whose strip [right edge, left edge] contains d at s (between overlapping strips,
  // the one whose centre is nearest). nullopt off the road.
  std::optional<int> LaneAt(double s, double d) const;
  std::optional<LanePosition> Locate(const Eigen::Vector2d& p) const;
  std::optional<LanePosition> Locate(const FrenetPoint& f) const;

  // The road frame at a Frenet position, the velocity given in the road frame.
  RoadFrame FrameAt(double s, double d, double v_long, double v_lat, double heading_rel) const;
  // The road frame of a world-frame state: projected onto the reference line (searching near
  // `hint_s` when given: a vehicle moves on from where it was), heading and speed resolved along
  // and across the road there.
  RoadFrame FrameOf(const Eigen::Vector2d& xy, double heading, double speed,
                    std::optional<double> hint_s = std::nullopt) const;

  // Lane centre as a Cartesian polyline over [s_begin, s_end], sampled every `step` m.
  Polyline LaneCentre(int lane_id, double step = 5.0) const;

  // A copy whose reference line runs `metres` further on along its last heading, with every main
  // lane that reaches the end of the road (within 1 m of the last lane end) continued to the new
  // end at its last width and offset. Ramps and lanes ending earlier stay as they are. For closed
  // loops on a recorded section: the ego and the planner's rollouts drive on past the section.
  // Precondition: metres >= 0 and finite (std::invalid_argument).
  Road ExtendedDownstream(double metres) const;

 private:
  std::string location_;
  Polyline reference_;
  std::vector<Lane> lanes_;
};

}  // namespace mpdm
