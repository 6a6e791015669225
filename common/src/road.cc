#include "mpdm/common/road.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "mpdm/common/error.h"

namespace mpdm {

namespace {

// Facing edges of estimated lanes rarely coincide exactly; a gap wider than this is a shoulder,
// a gore or a missing lane, and the lanes either side are not neighbours.
constexpr double kAdjacencyTolerance = 0.5;  // m
constexpr double kArcSampleSpacing = 2.0;    // m between the vertices of a curved reference

const Lane* FindLane(const std::vector<Lane>& lanes, int id) {
  const auto it = std::lower_bound(lanes.begin(), lanes.end(), id,
                                   [](const Lane& lane, int key) { return lane.id < key; });
  return it != lanes.end() && it->id == id ? &*it : nullptr;
}

// Between overlapping strips the nearest centre wins; exact ties go to the lower id (the left
// lane), which is where a point on a dividing line ends up.
const Lane* FindLaneAt(const std::vector<Lane>& lanes, double s, double d) {
  const Lane* best = nullptr;
  double best_gap = std::numeric_limits<double>::infinity();
  for (const Lane& lane : lanes) {
    if (!lane.ExistsAt(s)) continue;
    const double centre = lane.centre_offset(s);
    const double half_width = 0.5 * lane.width(s);
    // The edges as Lane::LeftEdge and RightEdge round them, so a point on an edge is inside.
    if (d > centre + half_width || d < centre - half_width) continue;
    const double gap = std::abs(d - centre);
    if (gap < best_gap) {
      best = &lane;
      best_gap = gap;
    }
  }
  return best;
}

bool Overlap(const SyntheticRoadSpec::ExtraLane& a, const SyntheticRoadSpec::ExtraLane& b) {
  return a.s_begin < b.s_end && b.s_begin < a.s_end;
}

Polyline ReferenceLine(double length, double curvature) {
  if (curvature == 0.0) return Polyline::Straight({0.0, 0.0}, 0.0, length);
  const auto segments =
      static_cast<std::size_t>(std::max(1.0, std::ceil(length / kArcSampleSpacing)));
  std::vector<Eigen::Vector2d> points;
  points.reserve(segments + 1);
  for (std::size_t k = 0; k <= segments; ++k) {
    const double angle =
        curvature * length * static_cast<double>(k) / static_cast<double>(segments);
    // 2 sin^2(a/2) rather than 1 - cos(a) keeps precision for gentle curves.
    const double half = std::sin(0.5 * angle);
    points.emplace_back(std::sin(angle) / curvature, 2.0 * half * half / curvature);
  }
  return Polyline(std::move(points));
}

}  // namespace

const char* ToString(LaneKind kind) {
  switch (kind) {
    case LaneKind::kMain:
      return "main";
    case LaneKind::kAuxiliary:
      return "auxiliary";
    case LaneKind::kOnRamp:
      return "on-ramp";
    case LaneKind::kOffRamp:
      return "off-ramp";
  }
  return "unknown";
}

Road::Road(std::string location, Polyline reference, std::vector<Lane> lanes)
    : location_(std::move(location)), reference_(std::move(reference)), lanes_(std::move(lanes)) {
  const auto name = [this](int id) {
    std::string out = "lane " + std::to_string(id);
    if (!location_.empty()) out += " on road " + location_;
    return out;
  };
  for (const Lane& lane : lanes_) {
    MPDM_CHECK_ARGUMENT(lane.id >= 1, name(lane.id), "lane ids start at 1");
    MPDM_CHECK_ARGUMENT(std::isfinite(lane.s_begin) && std::isfinite(lane.s_end), name(lane.id),
                        "s_begin and s_end must be finite");
    MPDM_CHECK_ARGUMENT(lane.s_begin < lane.s_end, name(lane.id),
                        "s_begin (" + FormatNumber(lane.s_begin) + " m) must be less than s_end (" +
                            FormatNumber(lane.s_end) + " m)");
    // Linear interpolation of positive samples is positive everywhere.
    for (double w : lane.width.ys()) {
      MPDM_CHECK_ARGUMENT(w > 0.0, name(lane.id),
                          "width must be positive, got " + FormatNumber(w) + " m");
    }
  }
  std::sort(lanes_.begin(), lanes_.end(), [](const Lane& a, const Lane& b) { return a.id < b.id; });
  for (std::size_t i = 1; i < lanes_.size(); ++i) {
    MPDM_CHECK_ARGUMENT(lanes_[i].id != lanes_[i - 1].id, name(lanes_[i].id),
                        "the id is used by more than one lane");
  }
}

Road Road::ExtendedDownstream(double metres) const {
  MPDM_CHECK_ARGUMENT(std::isfinite(metres) && metres >= 0.0, "Road::ExtendedDownstream",
                      "metres must be finite and non-negative, got " + FormatNumber(metres));
  double end = 0.0;
  for (const Lane& lane : lanes_) end = std::max(end, lane.s_end);
  std::vector<Lane> lanes = lanes_;
  for (Lane& lane : lanes) {
    // PiecewiseLinear holds its last sample beyond the end, so offset and width carry on.
    if (lane.kind == LaneKind::kMain && lane.s_end >= end - 1.0) lane.s_end += metres;
  }
  std::vector<Eigen::Vector2d> points = reference_.points();
  const double length = reference_.length();
  // The reference must reach the extended lanes even where it stopped short of the lanes' end.
  const double extra = std::max(end, length) + metres - length;
  const double heading = reference_.HeadingAt(length);
  if (extra > 0.0) {
    points.push_back(points.back() + extra * Eigen::Vector2d(std::cos(heading), std::sin(heading)));
  }
  return Road(location_, Polyline(std::move(points)), std::move(lanes));
}

Road Road::FromSpec(const SyntheticRoadSpec& spec) {
  MPDM_CHECK_ARGUMENT(spec.main_lanes >= 1, "main_lanes",
                      "must be at least 1, got " + std::to_string(spec.main_lanes));
  MPDM_CHECK_ARGUMENT(std::isfinite(spec.lane_width) && spec.lane_width > 0.0, "lane_width",
                      "must be positive and finite, got " + FormatNumber(spec.lane_width));
  MPDM_CHECK_ARGUMENT(std::isfinite(spec.length) && spec.length > 0.0, "length",
                      "must be positive and finite, got " + FormatNumber(spec.length));
  MPDM_CHECK_ARGUMENT(
      std::isfinite(spec.curvature) && std::abs(spec.curvature) * spec.length < std::numbers::pi,
      "curvature",
      "|curvature| * length must be less than pi, got |" + FormatNumber(spec.curvature) + "| * " +
          FormatNumber(spec.length));

  // First fit: each extra lane takes the innermost slot right of the main lanes that no earlier
  // extra lane occupies over an overlapping stretch.
  const std::size_t extras = spec.extra_lanes.size();
  std::vector<int> slot(extras, 1);
  int slots = 0;
  for (std::size_t j = 0; j < extras; ++j) {
    const SyntheticRoadSpec::ExtraLane& lane = spec.extra_lanes[j];
    const std::string field = "extra_lanes[" + std::to_string(j) + "]";
    MPDM_CHECK_ARGUMENT(std::isfinite(lane.s_begin) && std::isfinite(lane.s_end), field,
                        "s_begin and s_end must be finite");
    MPDM_CHECK_ARGUMENT(lane.s_begin >= 0.0 && lane.s_end <= spec.length, field,
                        "[" + FormatNumber(lane.s_begin) + ", " + FormatNumber(lane.s_end) +
                            "] m is not inside [0, " + FormatNumber(spec.length) + "] m");
    MPDM_CHECK_ARGUMENT(lane.s_begin < lane.s_end, field,
                        "s_begin (" + FormatNumber(lane.s_begin) + " m) must be less than s_end (" +
                            FormatNumber(lane.s_end) + " m)");
    for (bool moved = true; moved;) {
      moved = false;
      for (std::size_t k = 0; k < j; ++k) {
        if (slot[k] == slot[j] && Overlap(spec.extra_lanes[k], lane)) {
          ++slot[j];
          moved = true;
        }
      }
    }
    slots = std::max(slots, slot[j]);
  }
  const double road_width = spec.lane_width * (spec.main_lanes + slots);
  // Lanes lie right of the reference line, i.e. inside a right-hand curve; they must not reach
  // past its centre.
  MPDM_CHECK_ARGUMENT(spec.curvature >= 0.0 || -spec.curvature * road_width < 1.0, "curvature",
                      "the radius " + FormatNumber(1.0 / std::abs(spec.curvature)) +
                          " m of a right-hand curve must exceed the road width " +
                          FormatNumber(road_width) + " m");

  const auto centre = [&spec](int position) {  // 1-based lateral position from the left
    return -(position - 0.5) * spec.lane_width;
  };
  std::vector<Lane> lanes;
  lanes.reserve(static_cast<std::size_t>(spec.main_lanes) + extras);
  for (int i = 1; i <= spec.main_lanes; ++i) {
    Lane lane;
    lane.id = i;
    lane.kind = LaneKind::kMain;
    lane.s_begin = 0.0;
    lane.s_end = spec.length;
    lane.centre_offset = PiecewiseLinear(centre(i));
    lane.width = PiecewiseLinear(spec.lane_width);
    lanes.push_back(std::move(lane));
  }
  for (std::size_t j = 0; j < extras; ++j) {
    Lane lane;
    lane.id = spec.main_lanes + 1 + static_cast<int>(j);
    lane.kind = spec.extra_lanes[j].kind;
    lane.s_begin = spec.extra_lanes[j].s_begin;
    lane.s_end = spec.extra_lanes[j].s_end;
    lane.centre_offset = PiecewiseLinear(centre(spec.main_lanes + slot[j]));
    lane.width = PiecewiseLinear(spec.lane_width);
    lanes.push_back(std::move(lane));
  }
  return Road(spec.location, ReferenceLine(spec.length, spec.curvature), std::move(lanes));
}

double Road::s_begin() const {
  if (lanes_.empty()) return 0.0;
  double s = lanes_.front().s_begin;
  for (const Lane& l : lanes_) s = std::min(s, l.s_begin);
  return s;
}

double Road::s_end() const {
  if (lanes_.empty()) return 0.0;
  double s = lanes_.front().s_end;
  for (const Lane& l : lanes_) s = std::max(s, l.s_end);
  return s;
}

bool Road::HasLane(int id) const { return FindLane(lanes_, id) != nullptr; }

const Lane& Road::lane(int id) const {
  const Lane* found = FindLane(lanes_, id);
  if (found == nullptr) {
    throw std::out_of_range("unknown lane " + std::to_string(id) + " on road " + location_);
  }
  return *found;
}

std::optional<int> Road::LeftOf(int lane_id, double s) const {
  const double edge = lane(lane_id).LeftEdge(s);
  std::optional<int> left;
  for (const Lane& other : lanes_) {
    if (other.id >= lane_id) break;
    // The nearest qualifying id wins, i.e. the last one seen in ascending order.
    if (other.ExistsAt(s) && std::abs(other.RightEdge(s) - edge) <= kAdjacencyTolerance) {
      left = other.id;
    }
  }
  return left;
}

std::optional<int> Road::RightOf(int lane_id, double s) const {
  const double edge = lane(lane_id).RightEdge(s);
  for (const Lane& other : lanes_) {
    if (other.id <= lane_id) continue;
    if (other.ExistsAt(s) && std::abs(other.LeftEdge(s) - edge) <= kAdjacencyTolerance) {
      return other.id;
    }
  }
  return std::nullopt;
}

double Road::DividingOffset(int left_id, int right_id, double s) const {
  return 0.5 * (lane(left_id).RightEdge(s) + lane(right_id).LeftEdge(s));
}

std::optional<int> Road::LaneAt(double s, double d) const {
  const Lane* found = FindLaneAt(lanes_, s, d);
  if (found == nullptr) return std::nullopt;
  return found->id;
}

std::optional<LanePosition> Road::Locate(const Eigen::Vector2d& p) const {
  return Locate(reference_.Project(p));
}

std::optional<LanePosition> Road::Locate(const FrenetPoint& f) const {
  const Lane* found = FindLaneAt(lanes_, f.s, f.d);
  if (found == nullptr) return std::nullopt;
  LanePosition position;
  position.lane_id = found->id;
  position.s = f.s;
  position.d = f.d;
  position.d_centre = f.d - found->centre_offset(f.s);
  position.width = found->width(f.s);
  return position;
}

RoadFrame Road::FrameAt(double s, double d, double v_long, double v_lat, double heading_rel) const {
  RoadFrame o{s, d, v_long, v_lat, heading_rel, 0, 0.0, 3.66};
  if (const Lane* found = FindLaneAt(lanes_, s, d)) {
    o.lane_id = found->id;
    o.d_centre = d - found->centre_offset(s);
    o.lane_width = found->width(s);
    return o;
  }
  double best = std::numeric_limits<double>::infinity();
  for (const Lane& l : lanes_) {
    if (!l.ExistsAt(s)) continue;
    const double dc = d - l.centre_offset(s);
    if (std::abs(dc) < best) {
      best = std::abs(dc);
      o.d_centre = dc;
      o.lane_width = l.width(s);
    }
  }
  return o;
}

RoadFrame Road::FrameOf(const Eigen::Vector2d& xy, double heading, double speed,
                        std::optional<double> hint_s) const {
  const FrenetPoint f = hint_s ? reference_.Project(xy, *hint_s) : reference_.Project(xy);
  const double rel = WrapAngle(heading - reference_.HeadingAt(f.s));
  return FrameAt(f.s, f.d, speed * std::cos(rel), speed * std::sin(rel), rel);
}

Polyline Road::LaneCentre(int lane_id, double step) const {
  MPDM_CHECK_ARGUMENT(std::isfinite(step) && step > 0.0, "step",
                      "must be positive and finite, got " + FormatNumber(step));
  const Lane& l = lane(lane_id);
  const double span = l.s_end - l.s_begin;
  // Even spacing no longer than `step` avoids a sliver of a last segment.
  const auto segments = static_cast<std::size_t>(std::max(1.0, std::ceil(span / step)));
  std::vector<Eigen::Vector2d> points;
  points.reserve(segments + 1);
  for (std::size_t k = 0; k <= segments; ++k) {
    const double s =
        k == segments ? l.s_end
                      : l.s_begin + span * static_cast<double>(k) / static_cast<double>(segments);
    points.push_back(reference_.ToCartesian({s, l.centre_offset(s)}));
  }
  return Polyline(std::move(points));
}

}  // namespace mpdm
