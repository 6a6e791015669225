#pragma once
// The simulated human driver of the traffic generator: a mpdm::Driver that composes the shared
// closed-loop policies (IDM, pure pursuit, MOBIL, mpdm::LaneChangePolicy) into the behaviour the
// generated NGSIM data must show, so that lane-change intent is visible only in motion:
//
//   keeping     IDM blended with the constant-acceleration heuristic (the ACC model of Kesting,
//               Treiber and Helbing 2010, so that a cut-in is not answered with IDM's -8 m/s^2)
//               on the leader in the lane, in the lane continuing it (on-ramp -> auxiliary), in a
//               lane its footprint reaches into, and on a neighbour moving over into the lane; a
//               little courtesy braking for a neighbour waiting at the line; late braking for the
//               end of a lane it must leave. Pure pursuit on the lane centre shifted by a smooth
//               personal wander (smaller when crawling).
//   deciding    every decision_interval_s, staggered per driver, not within the first 60 m of
//               the road (the traffic about to enter behind is not there yet): a mandatory need
//               first (leave an on-ramp / auxiliary lane before it ends, reach the off-ramp
//               before the diverge), else MOBIL on the adjacent main lanes (its rule, or with
//               a choice scale the calibrated discrete choice among them); discretionary
//               decisions wait out a cool-down after the previous change.
//   preparing   waiting for an acceptable gap: the bumper gaps at least the driver's minimum and
//               the braking the change costs (self behind the new leader, the new follower, even
//               one still in the lane feeding the target) estimated with the same IDM + CAH model
//               drivers follow with, at most a share of safe_braking that grows with urgency; no
//               vehicle beyond the target lane moving into it. Meanwhile the driver drifts
//               towards the dividing line and, for a mandatory change, adapts its speed (matching
//               the target lane, slotting in behind a vehicle alongside, or pulling ahead of a
//               slower one). A discretionary change is given up when MOBIL stops favouring it or
//               after max_preparation_s; a mandatory one is not, and its urgency (growing to the
//               last point the change can start from) shrinks the accepted gaps.
//   executing   a mpdm::LaneChangePolicy, given the driver's gaps and safe and abort braking
//               (judged with the ACC blend, gap_coolness), checks the gap on the neighbours it
//               sees, plans and follows the path (at least 30 m long, so that slow-traffic changes
//               keep a gentle heading) and turns back on an overlap or when the new follower would
//               brake harder than the abort braking; the longitudinal command follows the same
//               leaders with the ACC blend. Astride the line out of a dead end the change is
//               forced: only an overlap holds it.
//
// Routes: a driver bound for the off-ramp that cannot reach it before the diverge becomes a
// mainline driver (a missed exit); a mainline driver carried onto the off-ramp becomes an exiting
// one. Both keep driving; the generator counts them.

#include <cstdint>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "mpdm/forward_sim/simulator.h"
#include "mpdm/policies/lane_policies.h"
#include "mpdm/policies/mobil.h"
#include "mpdm/traffic/driver_population.h"
#include "mpdm/traffic/scenario.h"

namespace mpdm {

// NGSIM v_Class.
enum class VehicleClass { kMotorcycle = 1, kAuto = 2, kTruck = 3 };

struct HumanRoute {
  bool exit = false;       // bound for the off-ramp
  bool from_ramp = false;  // entered from an on-ramp (only reported, the road tells the lane)
};

// A bottleneck as one run sees it: the scenario's cap with the phase of its oscillation.
struct SpeedCap {
  BottleneckSpec spec;
  double phase = 0.0;  // rad
  // The mean cap (m/s) at time t: spec.speed +- spec.wave_amplitude, smooth in t.
  double Speed(double t) const;
};

struct HumanDriverParams {
  // IDM (v0 is the free desired speed), pure pursuit, the lane-change path and gap acceptance
  // (safe_braking, min_lead_gap, min_lag_gap) of the LaneChangePolicy this driver uses.
  PolicyParams policy;
  MobilParams mobil;
  double desired_speed_factor = 1.0;  // scales a SpeedCap like the free desired speed
  double lane_change_duration_s = 4.5;
  double lane_offset_m = 0.0;        // steady offset of the target from the lane centre (left +)
  double wander_amplitude_m = 0.25;  // lateral offset of the target from the lane centre
  double wander_period_s = 12.0;
  double wander_phase = 0.0;  // rad
  // > 0: discretionary changes are a discrete choice (DriverPopulation::change_choice_scale),
  // drawn from a stream of this seed and the decision's time, so that clones decide alike.
  double choice_scale = 0.0;  // m/s^2
  std::uint64_t choice_seed = 0;
  double decision_interval_s = 1.0;
  double decision_offset_s = 0.0;  // [0, decision_interval_s): staggers the decisions
  double cooldown_s = 6.0;         // after a completed or aborted change
  double max_preparation_s = 4.0;  // discretionary: waiting for a gap at most this long
  // Mandatory changes: the urgency is 0 further than this (per lane change still needed) from
  // the deadline and grows linearly to 1 at it.
  double mandatory_distance_m = 250.0;
};

// Throws std::invalid_argument naming the first bad field (also the nested policy params).
void Validate(const HumanDriverParams& p);

// One driver drawn from the population. Desired speed = free_flow_speed * the drawn factor.
// Trucks are slower, keep longer gaps and accelerate less; motorcycles accelerate more. The
// lane-change duration T gives the path's min_duration and a lateral-acceleration limit
// 4 h / T^2 (h = lane_width), the peak of a two-arc path of that duration, but at least
// 0.6 m/s^2 so that the tracking keeps enough steering to settle in the target lane.
HumanDriverParams DrawHumanDriverParams(const DriverPopulation& population, double free_flow_speed,
                                        VehicleClass vehicle_class, double lane_width,
                                        std::mt19937_64& rng);

enum class LaneChangeReason { kDiscretionary, kMandatory };

struct LaneChangeEvent {
  enum class Type {
    kStarted,    // the vehicle left its lane centre along a lane-change path
    kCompleted,  // its centre crossed into the target lane
    kAborted,    // it turned back before crossing
  };
  Type type = Type::kStarted;
  LaneChangeReason reason = LaneChangeReason::kDiscretionary;
  int from_lane = 0, to_lane = 0;
  double t = 0;  // s, simulation time of the Act that saw it
};

enum class HumanPhase { kKeeping, kPreparing, kExecuting };

class HumanDriver : public Driver {
 public:
  // `cap` is the scenario's bottleneck (none: free road). Validates the params.
  HumanDriver(const HumanDriverParams& params, HumanRoute route,
              std::optional<SpeedCap> cap = std::nullopt);
  ~HumanDriver() override;
  HumanDriver(const HumanDriver& other);
  HumanDriver& operator=(const HumanDriver&) = delete;

  // Throws SimulationError naming the vehicle id when the control would be non-finite.
  Control Act(const World& world, std::size_t self, double t) override;
  std::unique_ptr<Driver> Clone() const override;
  std::string name() const override { return "human"; }

  HumanPhase phase() const { return phase_; }
  const HumanRoute& route() const { return route_; }
  const HumanDriverParams& params() const { return params_; }
  // The desired speed (m/s) at road position s and time t: v0, lowered towards a SpeedCap.
  double DesiredSpeed(double s, double t) const;

  // Lane-change events since the last call, oldest first; the driver's list is cleared.
  bool has_events() const { return !events_.empty(); }
  void TakeEvents(std::vector<LaneChangeEvent>* out);

 private:
  struct Topology;
  struct Need;

  const Topology& Topo(const Road& road);
  Need ComputeNeed(const World& world, std::size_t self, int lane);
  // Road length (m) a lane change takes at this speed.
  double Manoeuvre(double speed) const;
  bool Allowed(int target, double s, double speed) const;
  double FollowAccel(const World& world, std::size_t self, int lane, const IdmParams& idm,
                     const Need& need) const;
  double Steer(const World& world, std::size_t self, int lane, double offset) const;
  double LateralRoom(const World& world, std::size_t self, int lane) const;
  double Wander(double t, double speed) const;
  bool ContestedFromBeyond(const World& world, std::size_t self, int target) const;
  // A uniform in [0, 1) for the discrete lane choice at decision time t.
  double ChoiceUniform(double t) const;
  MobilResult Mobil(const World& world, std::size_t self, int lane, int target,
                    const IdmParams& idm) const;
  void Decide(const World& world, std::size_t self, int lane, double t, const Need& need);
  PolicyParams EffectiveParams(double urgency) const;
  Control Prepare(const World& world, std::size_t self, int lane, double t, const IdmParams& idm,
                  const Need& need);
  double ChangeAccel(const World& world, std::size_t self, int lane, const IdmParams& idm,
                     LaneChangePhase phase, double policy_accel) const;
  Control Hold(const World& world, std::size_t self, double t, const IdmParams& idm);
  Control Execute(const World& world, std::size_t self, int lane, double t, const IdmParams& idm);
  Control Keep(const World& world, std::size_t self, int lane, double t, double accel,
               double extra_offset) const;
  void EndChange(double t, bool aborted);
  void Emit(LaneChangeEvent::Type type, double t);

  HumanDriverParams params_;
  HumanRoute route_;
  std::optional<SpeedCap> cap_;
  std::shared_ptr<const Topology> topo_;  // immutable, shared by clones

  HumanPhase phase_ = HumanPhase::kKeeping;
  int last_lane_ = 0;
  double next_decision_t_ = -1.0;      // < 0: not yet scheduled
  double cooldown_until_ = -1e300;     // no discretionary decision before
  double mandatory_ready_t_ = -1e300;  // no mandatory one before
  // The change being prepared or executed.
  LaneChangeReason reason_ = LaneChangeReason::kDiscretionary;
  int direction_ = 0;  // -1 left, +1 right
  int origin_ = 0, target_ = 0;
  double prepare_start_t_ = 0, execute_start_t_ = 0, next_review_t_ = 0;
  double stuck_since_ = -1.0;  // waiting at a dead end since (s); < 0: not waiting
  bool started_ = false, crossed_ = false, aborted_ = false;
  bool holding_ = false;  // astride the line out of a dead end, waiting for the overlap to clear
  double hold_d_ = 0;     // the lateral position (road d) held
  std::unique_ptr<LaneChangePolicy> change_;
  std::vector<LaneChangeEvent> events_;
};

}  // namespace mpdm
