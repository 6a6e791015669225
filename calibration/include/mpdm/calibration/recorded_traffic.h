#pragma once
// What the calibration measures on a recording of full traffic (every vehicle seen, as in highD
// or generated traffic; common/recording.h): who is ahead and behind in each lane at each frame,
// car-following episodes with the real leader, the gaps a lane changer accepted and those it let
// pass (the critical-gap fit of fits.h), the lateral offsets of lane keepers (the wander fit), and
// lane-change rates per lane and per density.
//
// Gaps are bumper to bumper along the road (x), from the tracks' centres and lengths.

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "mpdm/calibration/car_following_data.h"
#include "mpdm/calibration/fits.h"
#include "mpdm/calibration/lane_choice.h"
#include "mpdm/common/recording.h"
#include "mpdm/policies/idm.h"

namespace mpdm {

// The vehicles of a recording frame by frame, sorted by lane and position: the neighbour
// queries below in O(log n) per frame. Keeps references into `recording`, which must outlive it.
class TrafficIndex {
 public:
  explicit TrafficIndex(const Recording& recording);

  struct Vehicle {
    std::size_t track = 0;  // into Recording::tracks
    const TrackPoint* point = nullptr;
  };

  const Recording& recording() const { return *recording_; }
  // Every vehicle at `frame` (empty outside the recording), sorted by (lane_id, x).
  std::span<const Vehicle> At(std::int32_t frame) const;
  // The nearest vehicle in `lane` at `frame` whose centre is ahead of or level with x, or strictly
  // behind x; `self` (a track index) is never returned. A vehicle level with x is the one ahead,
  // so that a vehicle alongside forms a gap of negative length rather than none.
  std::optional<Vehicle> Ahead(std::int32_t frame, int lane, double x, std::size_t self) const;
  std::optional<Vehicle> Behind(std::int32_t frame, int lane, double x, std::size_t self) const;

  // Bumper gap from vehicle `rear` to vehicle `front` (front's rear bumper minus rear's front
  // bumper; negative when they overlap along the road).
  double BumperGap(const Vehicle& rear, const Vehicle& front) const;

 private:
  const Recording* recording_;
  std::vector<std::vector<Vehicle>> frames_;  // index frame - recording.first_frame
};

// The crossing frames of each track of `recording` (index: track), and whether frame `f` lies
// within `margin` frames of one of them: what is near a lane change and what is lane keeping.
std::vector<std::vector<std::int32_t>> CrossingFramesByTrack(
    const Recording& recording, std::span<const LaneCrossing> crossings);
bool NearCrossing(const std::vector<std::int32_t>& frames, std::int32_t f, std::int32_t margin);

// The first frame of the lateral action that ends in crossing `c`: going back from the crossing,
// the first of the frames moving towards the target lane faster than `lateral_speed_mps`, at
// most `max_lookback_s` before it.
std::int32_t ActionStart(const Recording& recording, const LaneCrossing& c,
                         double lateral_speed_mps = 0.1, double max_lookback_s = 10.0);

// ------------------------------------------------------------------------------------------------
// Car following.

struct RecordedFollowingOptions {
  // highD's section is 420 m long, so a vehicle is seen for 13-20 s: shorter than the NGSIM
  // episodes' 15 s minimum, long enough for IDM's time gap and accelerations.
  double min_duration_s = 8.0;
  // Frames this close to a lane crossing of the follower are left out (its own lateral action
  // and the leader change it causes are not car following).
  double lane_change_margin_s = 3.0;
  // A leader further than this (bumper gap, m) is not followed: the follower drives free.
  double max_gap_m = 120.0;
};

// Episodes of a follower behind one and the same leader (the nearest vehicle ahead in its lane)
// over consecutive frames, at the recording's 10 Hz, with the tracks' real lengths: positions are
// the follower's front and the leader's rear bumper, speeds the tracks' vx. An episode ends where
// the leader changes, the gap leaves (0, max_gap_m] or a lane-change margin begins.
std::vector<CarFollowingEpisode> FollowingEpisodes(const TrafficIndex& index,
                                                   const RecordedFollowingOptions& options = {});

// ------------------------------------------------------------------------------------------------
// Gap acceptance.

struct GapObservationOptions {
  // When the gap counts as taken: the crossing of the dividing line (the centre enters the target
  // lane), or the start of the lateral action (ActionStart). On highD a fifth of the lateral
  // actions start while a vehicle is still alongside in the target lane: drivers drift towards
  // the line while they wait, so the action start is not yet the decision.
  bool at_crossing = true;
  // The window before that moment in which the lane changer is taken to be looking for a gap:
  // the adjacent gaps it let pass there are its rejected gaps.
  double search_window_s = 5.0;
  double lateral_speed_mps = 0.1;  // the action start (ActionStart), when !at_crossing
  double max_lookback_s = 10.0;
};

// One observation per crossing between main lanes: the target lane's lead and lag bumper gaps at
// the moment the gap is taken (accepted; +infinity where that lane holds nobody ahead or behind),
// and at every frame of the search window where the adjacent pair (lead, lag) was another pair
// than the accepted one, that frame's gaps (rejected). Frames where the target lane did not
// exist give nothing.
std::vector<GapObservation> GapObservations(const TrafficIndex& index,
                                            std::span<const LaneCrossing> crossings,
                                            const GapObservationOptions& options = {});

// ------------------------------------------------------------------------------------------------
// Lane choice.

struct LaneChoiceOptions {
  // The drivers' IDM (T, s0, a, b, delta; v0 below), as MOBIL judges itself and the others.
  IdmParams idm;
  // A driver's desired speed: that of its class, or its own top speed where that is higher.
  double car_desired_speed_mps = 36.0;
  double truck_desired_speed_mps = 25.0;
  // Brakings harder than this count as this (WithBrakingFloor of policies/mobil.h).
  double safe_braking = 4.0;
  // A decision every interval per vehicle (the traffic generator's decision_interval_s); the
  // lane it moves to is chosen in the interval holding the start of its lateral action
  // (ActionStart with the options below).
  double decision_interval_s = 1.0;
  double lateral_speed_mps = 0.1;
  double max_lookback_s = 10.0;
  // No decision is taken from an action start until this long after its crossing: changing and
  // settling in are not choosing to keep the lane (the generator's cool-down is 4-9 s).
  double after_change_s = 5.0;
  // Only where this much road is seen ahead of the front and behind the rear: a leader or
  // follower beyond the section's ends is unseen, not absent.
  double visible_margin_m = 80.0;
};

// One decision instant every options.decision_interval_s of every track on a main lane, with one
// option per adjacent main lane (LeftOf / RightOf of the road at the vehicle) and MOBIL's gains
// (MobilAccelerationsOf with the real neighbours and lengths, WithBrakingFloor; others_gain is the
// new follower's change plus the old follower's). Crossings between main lanes are the changes.
// In track order, then time; every observation gets `group`.
std::vector<LaneChoiceObservation> LaneChoiceObservations(const TrafficIndex& index,
                                                          std::span<const LaneCrossing> crossings,
                                                          const LaneChoiceOptions& options,
                                                          int group = 0);

// ------------------------------------------------------------------------------------------------
// Lateral wander.

struct WanderOptions {
  double lane_change_margin_s = 5.0;  // keep this far from every crossing of the track
  double min_duration_s = 6.0;        // shorter lane-keeping stretches are dropped
  double min_speed_mps = 5.0;         // crawling vehicles do not weave like moving ones
};

// Lateral offsets from the lane centre (m, left positive) of lane-keeping stretches, sampled at
// the file's frame rate (recording.source_frame_rate, so that 10 Hz resampling of a 5 Hz file
// adds no smoothness of its own), one series per stretch; the sampling step is
// 1 / source_frame_rate (rounded to whole 10 Hz frames).
std::vector<std::vector<double>> LaneKeepingOffsets(const Recording& recording,
                                                    std::span<const LaneCrossing> crossings,
                                                    const WanderOptions& options = {});
double LaneKeepingOffsetStep(const Recording& recording);

// ------------------------------------------------------------------------------------------------
// Lane-change rates.

struct LaneChangeRateCell {
  double vehicle_km = 0;
  std::size_t lane_changes = 0;
  double PerVehicleKm() const { return vehicle_km > 0 ? lane_changes / vehicle_km : 0.0; }
};

struct LaneChangeRates {
  std::vector<int> lanes;                       // main lane ids, from the median outwards
  std::vector<LaneChangeRateCell> per_lane;     // by the lane changed FROM, as `lanes`
  std::vector<double> density_edges;            // veh/km/lane over the main lanes at the frame
  std::vector<LaneChangeRateCell> per_density;  // density_edges.size() - 1 bins (outside: end)
  std::vector<LaneChangeRateCell> per_class;    // index 0 cars, 1 trucks
  // Vehicle-km per lane (as `lanes`) and class (0 cars, 1 trucks): where each class drives.
  std::vector<std::array<double, 2>> per_lane_class_km;
};

// Vehicle-km and crossings (counted at their frame) per lane, per density bin and per vehicle
// class, accumulated into `rates` (so several recordings add up). Density is the number of
// vehicles on the main lanes at the frame over their length, per lane. `rates` must have its
// density edges set (at least two, increasing); lanes are added as they are seen.
void AccumulateLaneChangeRates(const TrafficIndex& index, std::span<const LaneCrossing> crossings,
                               LaneChangeRates& rates);

}  // namespace mpdm
