#include "mpdm/dds/convert.h"

#include <cmath>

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
  msg_.trajectory = {static_cast<uint32_t>(trajectory_.size()),
                     static_cast<uint32_t>(trajectory_.size()), trajectory_.data(), false};
  msg_.evaluations = {static_cast<uint32_t>(evaluations_.size()),
                      static_cast<uint32_t>(evaluations_.size()), evaluations_.data(), false};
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
  msg_.vehicles = {static_cast<uint32_t>(vehicles_.size()), static_cast<uint32_t>(vehicles_.size()),
                   vehicles_.data(), false};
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

}  // namespace mpdm::dds
