#pragma once
// The planner node's picture of the scene, free of DDS: validated states in, per-vehicle
// histories and staleness out.
//
// Rules (docs/dds.md, "fault behaviour"):
//   - a sample failing CheckSample is dropped and counted by reason;
//   - per vehicle and writer, stamps must increase: a repeated stamp is dropped as
//     kDuplicateStamp, an older one as kOutOfOrder. A sample from another writer (another
//     publication handle: the source was restarted) starts the vehicle's history afresh;
//   - histories keep the newest max_history states within history_s of stamp time;
//   - a vehicle not heard of for forget_after_s (receive time) is forgotten, as is a disposed one;
//   - the ego is stale when not heard of for stale_after_s; the other vehicles are stale when
//     vehicles had been received but none for stale_after_s (the source went silent: planning on
//     an empty road would be wrong).
// Times: `now` is a monotonic receive clock in seconds (any origin), stamps the source's.

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "mpdm/common/road.h"
#include "mpdm/dds/convert.h"
#include "mpdm/planner/planner.h"

namespace mpdm::dds {

struct TrackerOptions {
  double history_s = 2.0;       // s of stamp time kept per vehicle
  int max_history = 20;         // states kept per vehicle (2 s at 10 Hz)
  double forget_after_s = 1.0;  // s without a sample before a vehicle is dropped
  double stale_after_s = 0.3;   // s without a sample before a stream is stale
  // m from the ego: farther vehicles are tracked but not handed to the planner (a source may
  // publish a whole road; the planner's rollouts and prediction need only the neighbourhood).
  double sensing_range = 150.0;
};

class SceneTracker {
 public:
  // `road` must outlive the tracker. Throws std::invalid_argument on non-positive options.
  SceneTracker(const Road* road, TrackerOptions options = {});

  // Each returns whether the sample was kept (else it was dropped and counted). `writer`
  // identifies the sample's writer (DDS publication handle).
  bool AddVehicle(const StateSample& sample, std::uint64_t writer, double now);
  bool AddEgo(const StateSample& sample, std::uint64_t writer, double now);
  void RemoveVehicle(std::int64_t id);
  // Forgets the vehicles not heard of for forget_after_s. The ego is never forgotten: its last
  // state is what a fallback brakes from.
  void Forget(double now);

  bool has_ego() const { return ego_.has_value(); }
  std::int64_t ego_id() const { return ego_ ? ego_->id : 0; }
  std::size_t vehicle_count() const { return vehicles_.size(); }
  // Why the inputs are stale ("ego stale: no EgoState for 0.52 s"), or nullopt when fresh.
  // Without any ego yet: "no ego state received".
  std::optional<std::string> Staleness(double now) const;
  // The scene at the ego's last stamp: the ego and every other tracked vehicle (a vehicle with the
  // ego's id is not listed twice). Precondition: has_ego() (std::logic_error otherwise).
  PlanningInput Input() const;

  const DropCounters& drops() const { return drops_; }
  long accepted() const { return accepted_; }

 private:
  struct Track {
    std::int64_t id = 0;
    std::uint64_t writer = 0;
    double last_rx = 0;  // receive time of the last accepted sample
    VehicleShape shape;
    std::vector<double> stamps;
    std::vector<VehicleState> states;
  };
  bool Accept(Track& track, bool fresh, const StateSample& sample, std::uint64_t writer,
              double now);
  TrackedVehicle ToTracked(const Track& track) const;

  const Road* road_;
  TrackerOptions options_;
  std::optional<Track> ego_;
  std::map<std::int64_t, Track> vehicles_;
  bool vehicles_seen_ = false;
  double last_vehicle_rx_ = 0;
  DropCounters drops_;
  long accepted_ = 0;
};

}  // namespace mpdm::dds
