// libFuzzer target for what a hostile or broken source can put on the planner's input topics,
// and for the decisions a sink reads. The bytes are a script of messages, any field any value
// (NaN, infinities, huge, raw bits), ids and stamps plausible or not, several writers, disposals
// and time steps, run through the planner node's path: FromMsg -> SceneTracker -> (when it has a
// fresh ego) Input -> MpdmPlanner::RunOnce on a 3-lane road. Properties, aborting on a
// violation: a state message converts to a sample and back unchanged (bit for bit); the tracker
// never hands the planner a vehicle that fails its checks, so RunOnce may refuse an input only
// with PlanningInputError; a decision message with any strings and sequence contents converts; a
// road message makes a road or is refused with InputError.
#include <fuzzer/FuzzedDataProvider.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "mpdm/common/error.h"
#include "mpdm/common/road.h"
#include "mpdm/dds/convert.h"
#include "mpdm/planner/planner.h"
#include "mpdm/prediction/behavior_predictor.h"

namespace mpdm {
namespace {

double Value(FuzzedDataProvider& in, double lo, double hi) {
  switch (in.ConsumeIntegralInRange(0, 9)) {
    case 0:
      return std::bit_cast<double>(in.ConsumeIntegral<std::uint64_t>());
    case 1: {
      constexpr double kSpecial[] = {NAN, INFINITY, -INFINITY, 1e300, -1e300, -0.0, 5e-324};
      return kSpecial[in.ConsumeIntegralInRange<std::size_t>(0, std::size(kSpecial) - 1)];
    }
    default:
      return in.ConsumeFloatingPointInRange(lo, hi);
  }
}

template <class Msg>
void FillState(FuzzedDataProvider& in, double now, Msg& msg) {
  msg.stamp = now - Value(in, 0.0, 0.3);
  msg.pose.x = Value(in, 0.0, 1200.0);
  msg.pose.y = Value(in, -12.0, 1.0);
  msg.pose.heading = Value(in, -0.3, 0.3);
  msg.speed = Value(in, 0.0, 45.0);
  msg.acceleration = Value(in, -8.0, 3.0);
  msg.curvature = Value(in, -0.01, 0.01);
  msg.length = Value(in, 3.0, 20.0);
  msg.width = Value(in, 1.5, 3.0);
  msg.lane_id = in.ConsumeBool() ? in.ConsumeIntegralInRange(0, 4) : in.ConsumeIntegral<int>();
}

std::int64_t Id(FuzzedDataProvider& in) {
  return in.ConsumeBool() ? in.ConsumeIntegralInRange<std::int64_t>(0, 7)
                          : in.ConsumeIntegral<std::int64_t>();
}

// memcmp: NaN payloads and signed zeros must survive too.
template <class Msg>
void CheckRoundTrip(const Msg& msg, const Msg& back) {
  if (std::memcmp(&msg, &back, sizeof msg) != 0) std::abort();
}

// A state message from the bytes, as a sample (checking the conversion's round trip).
template <class Msg>
StateSample StateMsg(FuzzedDataProvider& in, double now, std::int64_t Msg::*key,
                     Msg (*to_msg)(const StateSample&)) {
  Msg msg{};
  msg.*key = Id(in);
  FillState(in, now, msg);
  const StateSample sample = dds::FromMsg(msg);
  CheckRoundTrip(msg, to_msg(sample));
  return sample;
}

const Road& FuzzRoad() {
  static const Road road = [] {
    SyntheticRoadSpec spec;
    spec.main_lanes = 3;
    spec.length = 1500.0;
    return Road::FromSpec(spec);
  }();
  return road;
}

MpdmPlanner& Planner() {
  static MpdmPlanner& planner = []() -> MpdmPlanner& {
    auto* p = new MpdmPlanner(PlannerConfig{}, MakeConstantVelocityPredictor());
    p->Init(&FuzzRoad());
    return *p;
  }();
  return planner;
}

void FuzzDecision(FuzzedDataProvider& in) {
  std::vector<std::string> strings;
  strings.reserve(10);  // no reallocation: the message points into them
  const auto text = [&] { return strings.emplace_back(in.ConsumeRandomLengthString(40)).c_str(); };
  std::vector<mpdm_msgs_TrajectoryPoint> trajectory(in.ConsumeIntegralInRange(0, 16));
  for (auto& p : trajectory) p = {Value(in, 0, 8), Value(in, 0, 900), 0, 0, Value(in, 0, 40), 0};
  std::vector<mpdm_msgs_PolicyScore> scores(in.ConsumeIntegralInRange(0, 8));
  for (auto& s : scores) {
    s = {};
    s.policy = const_cast<char*>(text());
    s.target_lane = in.ConsumeIntegral<int>();
    s.score = Value(in, -1, 1);
  }
  mpdm_msgs_PlannerDecision msg{};
  msg.ego_id = Id(in);
  msg.stamp = Value(in, 0, 100);
  msg.policy = const_cast<char*>(text());
  msg.fallback_reason = const_cast<char*>(text());
  msg.target_lane = in.ConsumeIntegral<int>();
  dds::Borrow(msg.trajectory, trajectory);
  dds::Borrow(msg.evaluations, scores);
  msg.fallback = in.ConsumeBool();
  const dds::ReceivedDecision d = dds::FromMsg(msg);
  if (d.trajectory.size() != trajectory.size() || d.evaluations != scores.size()) std::abort();
}

// A road message with any points, lanes and knots: refused by name, or a road that answers
// queries.
void FuzzRoadMessage(FuzzedDataProvider& in) {
  std::vector<mpdm_msgs_Point2D> points(in.ConsumeIntegralInRange(0, 40));
  double x = 0;
  for (auto& p : points) p = {x += Value(in, 0.0, 50.0), Value(in, -5.0, 5.0)};
  std::vector<std::vector<double>> knots;
  knots.reserve(32);  // no reallocation: the lanes point into them
  const auto knots_into = [&](dds_sequence_double& seq, int n, double lo, double hi) {
    std::vector<double>& v = knots.emplace_back();
    double at = 0;
    for (int i = 0; i < n; ++i) v.push_back(at += Value(in, lo, hi));
    dds::Borrow(seq, v);
  };
  std::vector<mpdm_msgs_LaneGeometry> lanes(in.ConsumeIntegralInRange(0, 8));
  for (auto& l : lanes) {
    l.id = in.ConsumeIntegralInRange(-1, 9);
    l.kind = in.ConsumeIntegralInRange(-1, 4);
    l.s_begin = Value(in, 0, 100);
    l.s_end = Value(in, 100, 1000);
    const int n = in.ConsumeIntegralInRange(0, 4);
    knots_into(l.centre_s, n, 0, 300);
    knots_into(l.centre_d, in.ConsumeBool() ? n : n + 1, -4, 0);
    knots_into(l.width_s, 1, 0, 10);
    knots_into(l.width, 1, 2, 4);
  }
  mpdm_msgs_RoadDescription msg{};
  const std::string location = in.ConsumeRandomLengthString(16);
  msg.location = const_cast<char*>(location.c_str());
  dds::Borrow(msg.reference, points);
  dds::Borrow(msg.lanes, lanes);
  try {
    const Road road = dds::RoadFromMsg(msg);
    // A finite query: Locate refuses a non-finite point by contract (std::invalid_argument).
    road.Locate(Eigen::Vector2d(in.ConsumeFloatingPointInRange(0.0, 500.0),
                                in.ConsumeFloatingPointInRange(-10.0, 2.0)));
  } catch (const InputError&) {
  }
}

void FuzzScript(const std::uint8_t* data, std::size_t size) {
  FuzzedDataProvider in(data, size);
  SceneTracker tracker(&FuzzRoad());
  double now = 10.0;
  int plans = 0;
  for (int step = 0; step < 200 && in.remaining_bytes() > 0; ++step) {
    const std::uint64_t writer = in.ConsumeIntegralInRange<std::uint64_t>(1, 3);
    switch (in.ConsumeIntegralInRange(0, 7)) {
      case 0:
      case 1:
      case 2:
        tracker.AddVehicle(
            StateMsg<mpdm_msgs_TrackedVehicleState>(
                in, now, &mpdm_msgs_TrackedVehicleState::vehicle_id, dds::ToTrackedMsg),
            writer, now);
        break;
      case 3:
        tracker.AddEgo(
            StateMsg<mpdm_msgs_EgoState>(in, now, &mpdm_msgs_EgoState::ego_id, dds::ToEgoMsg),
            writer, now);
        break;
      case 4:
        tracker.RemoveVehicle(Id(in));
        break;
      case 5:
        now += in.ConsumeFloatingPointInRange(0.0, 1.5);
        tracker.Forget(now);
        if (plans < 2 && tracker.has_ego() && !tracker.Staleness(now)) {
          ++plans;
          try {
            Planner().RunOnce(tracker.Input());
          } catch (const PlanningInputError&) {
          }
        }
        break;
      case 6:
        FuzzDecision(in);
        break;
      default:
        FuzzRoadMessage(in);
    }
  }
}

}  // namespace
}  // namespace mpdm

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  mpdm::FuzzScript(data, size);
  return 0;
}
