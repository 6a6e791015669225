#pragma once
// The ego loop's picture of the scene: state samples in (from DDS messages, a simulator or a
// recording), validated once, per-vehicle 2 s histories and staleness out. The planner node, the
// closed-loop evaluation and the demos all see the scene through this one tracker.
//
// Rules (docs/dds.md, "fault behaviour"):
//   - a sample failing CheckSample is dropped and counted by reason;
//   - per vehicle and writer, stamps must increase: a repeated stamp is dropped as
//     kDuplicateStamp, an older one as kOutOfOrder. A sample from another writer (another
//     publication handle: the source was restarted) starts the vehicle's history afresh;
//   - histories keep the newest max_history states within history_s of stamp time;
//   - a vehicle not heard of for forget_after_s (receive time) is forgotten, as is a removed one;
//   - the ego is stale when not heard of for stale_after_s; the other vehicles are stale when
//     vehicles had been received but none for stale_after_s (the source went silent: planning on
//     an empty road would be wrong);
//   - the planner is handed the vehicles within sensing_range of the ego along the road (|delta s|
//     on the road's reference line), the distance its rollouts and prediction reason in.
// Times: `now` is a monotonic receive clock in seconds (any origin), stamps the source's.

#include <array>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "mpdm/common/road.h"
#include "mpdm/forward_sim/world.h"
#include "mpdm/planner/planner.h"

namespace mpdm {

// One observed vehicle state (what the state messages carry, and what a simulator or a
// recording reports per frame).
struct StateSample {
  std::int64_t id = 0;
  double stamp = 0;  // s, source clock
  VehicleState state;
  VehicleShape shape;
  int lane_id = 0;  // the source's lane (0: off the lanes); checked against the road
};

// A simulated vehicle as a sample at `stamp`.
StateSample SampleOf(const World::Vehicle& vehicle, double stamp);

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
// are the tracker's). std::nullopt when the sample is acceptable.
std::optional<DropReason> CheckSample(const StateSample& sample, const Road& road);

struct TrackerOptions {
  double history_s = 2.0;       // s of stamp time kept per vehicle
  int max_history = 20;         // states kept per vehicle (2 s at 10 Hz)
  double forget_after_s = 1.0;  // s without a sample before a vehicle is dropped
  double stale_after_s = 0.3;   // s without a sample before a stream is stale
  // m from the ego along the road: farther vehicles are tracked but not handed to the planner
  // (a source may publish a whole road; the rollouts and prediction need the neighbourhood).
  double sensing_range = 150.0;
};

class SceneTracker {
 public:
  // `road` must outlive the tracker. Throws std::invalid_argument on non-positive options.
  SceneTracker(const Road* road, TrackerOptions options = {});

  // Each returns whether the sample was kept (else it was dropped and counted). `writer`
  // identifies the sample's writer (DDS publication handle; any constant for one source).
  bool AddVehicle(const StateSample& sample, std::uint64_t writer, double now);
  bool AddEgo(const StateSample& sample, std::uint64_t writer, double now);
  void RemoveVehicle(std::int64_t id);
  // A new road (the source's map changed): every history is dropped (its lanes were the old
  // road's), the drop counters are kept. `road` must outlive the tracker; not null.
  void ChangeRoad(const Road* road);
  // Forgets the vehicles not heard of for forget_after_s. The ego is never forgotten: its last
  // state is what a fallback brakes from.
  void Forget(double now);

  // A whole frame of a simulated world at `stamp` (received at `stamp`): vehicle `ego` as the
  // ego, every other one as a vehicle, and the vehicles no longer in the world removed (the
  // source saw them leave). The closed-loop evaluation's sensor.
  void ObserveFrame(const World& world, std::size_t ego, double stamp);

  bool has_ego() const { return ego_.has_value(); }
  std::int64_t ego_id() const { return ego_ ? ego_->id : 0; }
  std::size_t vehicle_count() const { return vehicles_.size(); }
  // Why the inputs are stale ("ego stale: no EgoState for 0.52 s"), or nullopt when fresh.
  // Without any ego yet: "no ego state received".
  std::optional<std::string> Staleness(double now) const;
  // The scene at the ego's last stamp: the ego and every other tracked vehicle within
  // sensing_range (a vehicle with the ego's id is not listed twice), in id order. Precondition:
  // has_ego() (std::logic_error otherwise).
  PlanningInput Input() const;

  const DropCounters& drops() const { return drops_; }
  long accepted() const { return accepted_; }

 private:
  struct Track {
    std::int64_t id = 0;
    std::uint64_t writer = 0;
    double last_rx = 0;  // receive time of the last accepted sample
    double s = 0;        // along the road's reference line, at the last accepted sample
    VehicleShape shape;
    std::vector<double> stamps;
    std::vector<VehicleState> states;
  };
  bool Accept(Track& track, bool fresh, const StateSample& sample, std::uint64_t writer,
              double now);

  const Road* road_;
  TrackerOptions options_;
  std::optional<Track> ego_;
  std::map<std::int64_t, Track> vehicles_;
  bool vehicles_seen_ = false;
  double last_vehicle_rx_ = 0;
  DropCounters drops_;
  long accepted_ = 0;
};

}  // namespace mpdm
