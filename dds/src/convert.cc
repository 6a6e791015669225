#include "mpdm/dds/convert.h"

#include <cmath>
#include <stdexcept>

#include "mpdm/common/error.h"

namespace mpdm::dds {
namespace {

// TrackedVehicleState and EgoState have the same fields under a different key name.
template <class Msg>
StateSample FromStateMsg(const Msg& msg, std::int64_t id) {
  StateSample s;
  s.id = id;
  s.stamp = msg.stamp;
  s.state = {.x = msg.pose.x,
             .y = msg.pose.y,
             .heading = msg.pose.heading,
             .speed = msg.speed,
             .accel = msg.acceleration,
             .curvature = msg.curvature};
  s.shape = {.length = msg.length, .width = msg.width};
  s.lane_id = msg.lane_id;
  return s;
}

template <class Msg>
Msg ToStateMsg(const StateSample& s) {
  Msg msg{};
  msg.stamp = s.stamp;
  msg.pose = {s.state.x, s.state.y, s.state.heading};
  msg.speed = s.state.speed;
  msg.acceleration = s.state.accel;
  msg.curvature = s.state.curvature;
  msg.length = s.shape.length;
  msg.width = s.shape.width;
  msg.lane_id = s.lane_id;
  return msg;
}

}  // namespace

StateSample FromMsg(const mpdm_msgs_TrackedVehicleState& msg) {
  return FromStateMsg(msg, msg.vehicle_id);
}

StateSample FromMsg(const mpdm_msgs_EgoState& msg) { return FromStateMsg(msg, msg.ego_id); }

mpdm_msgs_TrackedVehicleState ToTrackedMsg(const StateSample& sample) {
  auto msg = ToStateMsg<mpdm_msgs_TrackedVehicleState>(sample);
  msg.vehicle_id = sample.id;
  return msg;
}

mpdm_msgs_EgoState ToEgoMsg(const StateSample& sample) {
  auto msg = ToStateMsg<mpdm_msgs_EgoState>(sample);
  msg.ego_id = sample.id;
  return msg;
}

DecisionMessage::DecisionMessage(const Decision& d, std::int64_t ego_id)
    : policy_(ToString(d.policy)), reason_(d.fallback_reason) {
  trajectory_.reserve(d.trajectory.size());
  for (const TrajectoryPoint& p : d.trajectory) {
    trajectory_.push_back({p.t, p.x, p.y, p.heading, p.speed, p.accel});
  }
  policy_names_.reserve(d.evaluations.size());
  for (const PolicyEvaluation& e : d.evaluations) policy_names_.push_back(ToString(e.policy));
  evaluations_.reserve(d.evaluations.size());
  for (std::size_t i = 0; i < d.evaluations.size(); ++i) {
    const PolicyEvaluation& e = d.evaluations[i];
    evaluations_.push_back({.policy = policy_names_[i].data(),
                            .target_lane = e.target_lane,
                            .scenarios = e.scenarios,
                            .expected = e.expected,
                            .worst = e.worst,
                            .cvar = e.cvar,
                            .score = e.score,
                            .safe = e.safe});
  }
  msg_.ego_id = ego_id;
  msg_.stamp = d.input_stamp;
  msg_.policy = policy_.data();
  msg_.target_lane = d.target_lane;
  Borrow(msg_.trajectory, trajectory_);
  Borrow(msg_.evaluations, evaluations_);
  msg_.fallback = d.fallback;
  msg_.fallback_reason = reason_.data();
  msg_.planning_time = d.planning_seconds;
  msg_.scenarios = d.scenarios_sampled;
  msg_.deadline_hit = d.deadline_hit;
}

PredictionMessage::PredictionMessage(const std::vector<BehaviorLikelihood>& predictions,
                                     double stamp, std::int64_t ego_id, std::string model)
    : model_(std::move(model)) {
  vehicles_.reserve(predictions.size());
  for (const BehaviorLikelihood& b : predictions) {
    vehicles_.push_back({.vehicle_id = b.id,
                         .p_lane_keep = b.p[0],
                         .p_change_left = b.p[1],
                         .p_change_right = b.p[2],
                         .source = static_cast<mpdm_msgs_LikelihoodSource>(b.source)});
  }
  msg_.ego_id = ego_id;
  msg_.stamp = stamp;
  msg_.model = model_.data();
  Borrow(msg_.vehicles, vehicles_);
}

ReceivedDecision FromMsg(const mpdm_msgs_PlannerDecision& msg) {
  ReceivedDecision d;
  d.ego_id = msg.ego_id;
  d.stamp = msg.stamp;
  d.policy_name = msg.policy != nullptr ? msg.policy : "";
  d.policy = ParseEgoPolicy(d.policy_name);
  d.target_lane = msg.target_lane;
  d.trajectory.reserve(msg.trajectory._length);
  for (uint32_t i = 0; i < msg.trajectory._length; ++i) {
    const mpdm_msgs_TrajectoryPoint& p = msg.trajectory._buffer[i];
    d.trajectory.push_back({p.t, p.x, p.y, p.heading, p.speed, p.accel});
  }
  d.fallback = msg.fallback;
  d.fallback_reason = msg.fallback_reason != nullptr ? msg.fallback_reason : "";
  d.planning_time = msg.planning_time;
  d.scenarios = msg.scenarios;
  d.deadline_hit = msg.deadline_hit;
  d.evaluations = msg.evaluations._length;
  return d;
}

namespace {

constexpr std::uint32_t kMaxReferencePoints = 1'000'000;
constexpr std::uint32_t kMaxLanes = 64;
constexpr std::uint32_t kMaxKnots = 100'000;

PiecewiseLinear KnotsFromMsg(const dds_sequence_double& xs, const dds_sequence_double& ys,
                             const std::string& where) {
  if (xs._length == 0 || xs._length != ys._length || xs._length > kMaxKnots) {
    throw InputError(where + ": " + std::to_string(xs._length) + " knots and " +
                     std::to_string(ys._length) + " values (need 1.." + std::to_string(kMaxKnots) +
                     ", equal)");
  }
  std::vector<double> x(xs._buffer, xs._buffer + xs._length),
      y(ys._buffer, ys._buffer + ys._length);
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (!std::isfinite(x[i]) || !std::isfinite(y[i])) throw InputError(where + ": not finite");
    if (i > 0 && !(x[i] > x[i - 1])) throw InputError(where + ": knots not increasing");
  }
  return PiecewiseLinear(std::move(x), std::move(y));
}

}  // namespace

RoadMessage::RoadMessage(const Road& road, std::uint32_t version) : location_(road.location()) {
  for (const Eigen::Vector2d& p : road.reference().points()) reference_.push_back({p.x(), p.y()});
  knots_.reserve(4 * road.lanes().size());  // no reallocation: the lanes point into them
  for (const Lane& lane : road.lanes()) {
    mpdm_msgs_LaneGeometry g{};
    g.id = lane.id;
    g.kind = static_cast<std::int32_t>(lane.kind);
    g.s_begin = lane.s_begin;
    g.s_end = lane.s_end;
    Borrow(g.centre_s, knots_.emplace_back(lane.centre_offset.xs()));
    Borrow(g.centre_d, knots_.emplace_back(lane.centre_offset.ys()));
    Borrow(g.width_s, knots_.emplace_back(lane.width.xs()));
    Borrow(g.width, knots_.emplace_back(lane.width.ys()));
    lanes_.push_back(g);
  }
  msg_.road_id = 0;
  msg_.version = version;
  msg_.location = location_.data();
  Borrow(msg_.reference, reference_);
  Borrow(msg_.lanes, lanes_);
}

Road RoadFromMsg(const mpdm_msgs_RoadDescription& msg) {
  const std::string where = "road message (version " + std::to_string(msg.version) + ")";
  if (msg.reference._length < 2 || msg.reference._length > kMaxReferencePoints) {
    throw InputError(where + ": reference has " + std::to_string(msg.reference._length) +
                     " points (need 2.." + std::to_string(kMaxReferencePoints) + ")");
  }
  if (msg.lanes._length == 0 || msg.lanes._length > kMaxLanes) {
    throw InputError(where + ": " + std::to_string(msg.lanes._length) + " lanes (need 1.." +
                     std::to_string(kMaxLanes) + ")");
  }
  std::vector<Eigen::Vector2d> points;
  points.reserve(msg.reference._length);
  for (std::uint32_t i = 0; i < msg.reference._length; ++i) {
    const mpdm_msgs_Point2D& p = msg.reference._buffer[i];
    if (!std::isfinite(p.x) || !std::isfinite(p.y)) {
      throw InputError(where + ": reference point " + std::to_string(i) + " not finite");
    }
    points.emplace_back(p.x, p.y);
  }
  std::vector<Lane> lanes;
  for (std::uint32_t i = 0; i < msg.lanes._length; ++i) {
    const mpdm_msgs_LaneGeometry& g = msg.lanes._buffer[i];
    const std::string lane = where + ": lane " + std::to_string(g.id);
    if (g.kind < 0 || g.kind > static_cast<int>(LaneKind::kOffRamp)) {
      throw InputError(lane + ": unknown kind " + std::to_string(g.kind));
    }
    if (!std::isfinite(g.s_begin) || !std::isfinite(g.s_end)) {
      throw InputError(lane + ": s_begin / s_end not finite");
    }
    Lane l;
    l.id = g.id;
    l.kind = static_cast<LaneKind>(g.kind);
    l.s_begin = g.s_begin;
    l.s_end = g.s_end;
    l.centre_offset = KnotsFromMsg(g.centre_s, g.centre_d, lane + " centre");
    l.width = KnotsFromMsg(g.width_s, g.width, lane + " width");
    lanes.push_back(std::move(l));
  }
  try {
    return Road(msg.location != nullptr ? msg.location : "", Polyline(std::move(points)),
                std::move(lanes));
  } catch (const std::invalid_argument& e) {
    throw InputError(where + ": " + e.what());
  }
}

}  // namespace mpdm::dds
