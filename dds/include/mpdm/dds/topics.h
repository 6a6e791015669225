#pragma once
// The topics of the planner service and their QoS, in one place (docs/dds.md has the table):
//
//   topic                    type                           QoS
//   mpdm/tracked_vehicles    mpdm_msgs_TrackedVehicleState  StateQos: reliable, keep-last-1 per
//                                                           vehicle, volatile, deadline
//   mpdm/ego_state           mpdm_msgs_EgoState             StateQos
//   mpdm/behavior_prediction mpdm_msgs_BehaviorPrediction   OutputQos: reliable, keep-last-1,
//                                                           volatile, deadline offered
//   mpdm/planner_decision    mpdm_msgs_PlannerDecision      OutputQos (the simulator requests
//                                                           the deadline: a lost planner shows)
//
//   mpdm/road                mpdm_msgs_RoadDescription      RoadQos: reliable, keep-last-1,
//                                                           transient-local
//
// Nodes run on the loopback configuration shipped in dds/config/loopback.xml unless the user set
// CYCLONEDDS_URI (UseLoopbackConfigUnlessSet).

#include <limits>
#include <string>

#include "mpdm/dds/entities.h"
#include "mpdm_msgs.h"

namespace mpdm::dds {

inline constexpr const char* kTrackedVehiclesTopic = "mpdm/tracked_vehicles";
inline constexpr const char* kEgoStateTopic = "mpdm/ego_state";
inline constexpr const char* kBehaviorPredictionTopic = "mpdm/behavior_prediction";
inline constexpr const char* kPlannerDecisionTopic = "mpdm/planner_decision";
inline constexpr const char* kRoadTopic = "mpdm/road";

// The stale threshold of the state streams: 3 missed frames at 10 Hz.
inline constexpr double kDefaultStateDeadlineS = 0.3;

// States: only the newest state of a vehicle matters (a late one is useless to a planner), but
// none may be lost on a healthy link; a source that stops writing an instance misses the
// deadline. Writers offer and readers request the same period: a reader's request must be
// >= the writer's offer, else DDS does not match them at all (so a planner run with a shorter
// --state-deadline than its source would hear nothing).
Qos StateQos(double deadline_s = kDefaultStateDeadlineS);
// The planner's outputs come at least this often while it has an ego (a fallback when stale).
inline constexpr double kOutputDeadlineS = 0.5;
inline constexpr double kNoDeadline = std::numeric_limits<double>::infinity();

// Predictions and decisions: the newest one per ego. Writers offer kOutputDeadlineS; a reader
// requests a deadline >= that to be told of a lost planner (a shorter request does not match the
// writer at all), or kNoDeadline.
Qos OutputQos(double deadline_s = kOutputDeadlineS);

// The road: the newest one, kept by its writer for late joiners; no deadline (it is static).
Qos RoadQos();

template <>
struct MessageTraits<mpdm_msgs_TrackedVehicleState> {
  static const dds_topic_descriptor_t& descriptor() { return mpdm_msgs_TrackedVehicleState_desc; }
};
template <>
struct MessageTraits<mpdm_msgs_EgoState> {
  static const dds_topic_descriptor_t& descriptor() { return mpdm_msgs_EgoState_desc; }
};
template <>
struct MessageTraits<mpdm_msgs_BehaviorPrediction> {
  static const dds_topic_descriptor_t& descriptor() { return mpdm_msgs_BehaviorPrediction_desc; }
};
template <>
struct MessageTraits<mpdm_msgs_RoadDescription> {
  static const dds_topic_descriptor_t& descriptor() { return mpdm_msgs_RoadDescription_desc; }
};
template <>
struct MessageTraits<mpdm_msgs_PlannerDecision> {
  static const dds_topic_descriptor_t& descriptor() { return mpdm_msgs_PlannerDecision_desc; }
};

// The shipped loopback configuration (interface lo, no multicast, unicast discovery of the
// participant indices 0..MaxAutoParticipantIndex on 127.0.0.1): MPDM_DDS_CONFIG when set in the
// environment, else loopback.xml in the source tree or the installed layout
// (<prefix>/share/vbin_mpdm/dds; DataDirectories in mpdm/common/data_files.h). Throws InputError
// naming the places it looked when there is none.
std::string LoopbackConfigPath();
// Sets CYCLONEDDS_URI to file://LoopbackConfigPath() unless it is already set (then the file is
// not looked for); returns the value in effect. Must run before the first participant of the
// process is created.
std::string UseLoopbackConfigUnlessSet();

}  // namespace mpdm::dds
