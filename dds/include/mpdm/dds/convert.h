#pragma once
// Messages (msgs/, generated C structs) <-> the planner's structs, in one place, with the
// validation of incoming states. A sample that fails validation is dropped and counted by reason
// (DropCounters); nothing here throws on bad field values.

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "mpdm/common/road.h"
#include "mpdm/forward_sim/vehicle.h"
#include "mpdm/planner/planner.h"
#include "mpdm_msgs.h"

namespace mpdm::dds {

// A vehicle state as the messages carry it (TrackedVehicleState and EgoState share the fields).
struct StateSample {
  std::int64_t id = 0;
  double stamp = 0;  // s, source clock
  VehicleState state;
  VehicleShape shape;
  int lane_id = 0;  // 0: off the lanes
};

StateSample FromMsg(const mpdm_msgs_TrackedVehicleState& msg);
StateSample FromMsg(const mpdm_msgs_EgoState& msg);
mpdm_msgs_TrackedVehicleState ToTrackedMsg(const StateSample& sample);
mpdm_msgs_EgoState ToEgoMsg(const StateSample& sample);

// Why an incoming sample was dropped.
enum class DropReason : int {
  kNonFinite,       // a NaN or infinite field
  kAbsurdSpeed,     // speed < 0 or > kMaxSpeed
  kAbsurdAccel,     // |acceleration| > kMaxAccel
  kAbsurdShape,     // length or width <= 0 or > kMaxSize
  kUnknownLane,     // lane id not 0 and not a lane of the road
  kDuplicateStamp,  // the same stamp as the last accepted sample of that vehicle and writer
  kOutOfOrder,      // an older stamp than the last accepted one
  kCount
};
inline constexpr int kDropReasonCount = static_cast<int>(DropReason::kCount);
// "non_finite", "absurd_speed", ..., the names the status lines and docs use.
const char* ToString(DropReason reason);

inline constexpr double kMaxSpeed = 100.0;  // m/s
inline constexpr double kMaxAccel = 20.0;   // m/s^2
inline constexpr double kMaxSize = 30.0;    // m

struct DropCounters {
  std::array<long, kDropReasonCount> by_reason{};
  void Count(DropReason reason) { ++by_reason[static_cast<int>(reason)]; }
  long operator[](DropReason reason) const { return by_reason[static_cast<int>(reason)]; }
  long total() const;
  // "none" or "absurd_speed=2 unknown_lane=1" (the non-zero reasons).
  std::string Summary() const;
};

// The checks a single sample must pass (the order checks need the vehicle's previous stamp and
// are the tracker's, see tracker.h). std::nullopt when the sample is acceptable.
std::optional<DropReason> CheckSample(const StateSample& sample, const Road& road);

// Output messages own their strings and sequences: msg() points into this object, which is
// therefore neither copyable nor movable; msg() is valid for its lifetime.
class DecisionMessage {
 public:
  DecisionMessage(const Decision& decision, std::int64_t ego_id);
  DecisionMessage(const DecisionMessage&) = delete;
  DecisionMessage& operator=(const DecisionMessage&) = delete;
  const mpdm_msgs_PlannerDecision& msg() const { return msg_; }

 private:
  std::string policy_, reason_;
  std::vector<std::string> policy_names_;
  std::vector<mpdm_msgs_TrajectoryPoint> trajectory_;
  std::vector<mpdm_msgs_PolicyScore> evaluations_;
  mpdm_msgs_PlannerDecision msg_{};
};

class PredictionMessage {
 public:
  // `vehicles` in the order of `predictions` (Decision::predictions are of input.vehicles).
  PredictionMessage(const std::vector<BehaviorLikelihood>& predictions, double stamp,
                    std::int64_t ego_id, std::string model);
  PredictionMessage(const PredictionMessage&) = delete;
  PredictionMessage& operator=(const PredictionMessage&) = delete;
  const mpdm_msgs_BehaviorPrediction& msg() const { return msg_; }

 private:
  std::string model_;
  std::vector<mpdm_msgs_VehicleBehavior> vehicles_;
  mpdm_msgs_BehaviorPrediction msg_{};
};

// A received decision as the simulator and the tests use it.
struct ReceivedDecision {
  std::int64_t ego_id = 0;
  double stamp = 0;
  std::optional<EgoPolicy> policy;  // nullopt when the name is not a known policy
  std::string policy_name;
  int target_lane = 0;
  std::vector<TrajectoryPoint> trajectory;
  bool fallback = false;
  std::string fallback_reason;
  double planning_time = 0;
  int scenarios = 0;
  bool deadline_hit = false;
  std::size_t evaluations = 0;
};
ReceivedDecision FromMsg(const mpdm_msgs_PlannerDecision& msg);

}  // namespace mpdm::dds
