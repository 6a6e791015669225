#pragma once
// Messages (msgs/, generated C structs) <-> the planner's structs, in one place, with the
// validation of incoming states left to the tracker (planner/tracker.h: a sample that fails it is
// dropped and counted by reason); nothing here throws on bad field values.

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "mpdm/common/road.h"
#include "mpdm/forward_sim/vehicle.h"
#include "mpdm/planner/planner.h"
#include "mpdm/planner/tracker.h"
#include "mpdm_msgs.h"

namespace mpdm::dds {

// StateSample, its checks and the drop counters are the tracker's (planner/tracker.h): the
// messages carry a sample's fields.
StateSample FromMsg(const mpdm_msgs_TrackedVehicleState& msg);
StateSample FromMsg(const mpdm_msgs_EgoState& msg);
mpdm_msgs_TrackedVehicleState ToTrackedMsg(const StateSample& sample);
mpdm_msgs_EgoState ToEgoMsg(const StateSample& sample);

// Points the DDS sequence `seq` at the elements of `elements`, which keeps them (the sequence
// neither owns nor releases them): valid while `elements` is neither resized nor destroyed.
template <class Seq, class T>
void Borrow(Seq& seq, std::vector<T>& elements) {
  seq._maximum = seq._length = static_cast<std::uint32_t>(elements.size());
  seq._buffer = elements.data();
  seq._release = false;
}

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

// The road as a message; msg() points into this object (neither copyable nor movable).
class RoadMessage {
 public:
  RoadMessage(const Road& road, std::uint32_t version);
  RoadMessage(const RoadMessage&) = delete;
  RoadMessage& operator=(const RoadMessage&) = delete;
  const mpdm_msgs_RoadDescription& msg() const { return msg_; }

 private:
  std::string location_;
  std::vector<mpdm_msgs_Point2D> reference_;
  std::vector<std::vector<double>> knots_;  // four per lane: centre_s, centre_d, width_s, width
  std::vector<mpdm_msgs_LaneGeometry> lanes_;
  mpdm_msgs_RoadDescription msg_{};
};
// The road a message describes. Throws InputError naming the field on a message that does not
// make a road: fewer than 2 reference points, a non-finite value, knots not increasing or of
// unequal lengths, an unknown lane kind, a lane id < 1 or repeated, s_begin >= s_end, a width
// <= 0; at most 1,000,000 reference points and 64 lanes (a hostile size is refused before it is
// copied).
Road RoadFromMsg(const mpdm_msgs_RoadDescription& msg);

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
