#include "mpdm/traffic/human_driver.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

#include "mpdm/common/error.h"
#include "mpdm/policies/idm.h"
#include "mpdm/policies/pure_pursuit.h"

namespace mpdm {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kTwoPi = 2.0 * std::numbers::pi;
// Lanes continue one another (on-ramp -> auxiliary -> off-ramp) when one begins within this of
// where the other ends (m) with centres less than a quarter lane apart.
constexpr double kJoinTolerance = 1.0;
// How far before the end of its lane a driver also watches the leader in the continuing lane (m);
// beyond the IDM interaction range at highway speeds.
constexpr double kLookBeyondEnd = 150.0;
// Drivers stop this far before a dead end (m) rather than nose past it.
constexpr double kStopMargin = 1.0;
// A discretionary change being prepared is reviewed this often (s).
constexpr double kReviewInterval = 0.5;
// A mandatory change can follow the previous one after this long at the earliest (s), so a
// driver crossing several lanes to an exit settles in each.
constexpr double kMandatoryPause = 2.5;
// Neighbours offset this far towards the own lane (m), beyond the personal wander, or moving
// towards it this fast (m/s) are taken as about to enter it.
// Both lie beyond what the personal wander produces (about 0.4 m and 0.35 m/s at most), as does
// a heading of kIntrusionHeading (rad) towards the lane, the cue of a slow lane change.
constexpr double kIntrusionOffset = 0.5;
constexpr double kIntrusionSpeed = 0.45;
constexpr double kIntrusionHeading = 0.04;
// Vehicles beyond the target lane within this bumper gap (m) that move into it contest the gap.
constexpr double kContestGap = 15.0;
// No lane change is decided within this distance (m) of the upstream end of the road.
constexpr double kNoChangeZone = 60.0;
// Stopping at the end of a lane: braking starts when the deceleration needed reaches this share
// of the comfortable one, and at least kLateBrakingMin; within kCloseToLine (m) IDM brings the
// vehicle to rest.
constexpr double kLateBrakingShare = 2.0;
constexpr double kLateBrakingMin = 3.0;  // m/s^2
constexpr double kCloseToLine = 8.0;
// Merging out of a dead end: vehicles wait this far before its end (m), and start the change
// only once rolling at kMinChangeSpeed (m/s): from standstill the path would be a hairpin.
constexpr double kWaitBeforeEnd = 20.0;
constexpr double kMinChangeSpeed = 4.0;
constexpr double kMinOriginGap = 5.0;  // m
// Zipper merging: a vehicle stopped within kWaitBeforeEnd + kZipperReach (m) of the end of its
// lane is let in by the traffic beside it, braking at most (kZipperBraking + politeness) b.
constexpr double kZipperReach = 15.0;
constexpr double kZipperBraking = 0.3;
constexpr double kZipperGap = 8.0;        // m
constexpr double kOriginWatchTime = 1.0;  // s of travel within which the origin-lane leader binds
// Waiting at a dead end, the urgency rises beyond 1 by up to kMaxForcing over kForcingTime (s).
constexpr double kMaxForcing = 0.5;
constexpr double kForcingTime = 20.0;
// Share of safe_braking a discretionary change may cost the new follower (urgency raises it).
constexpr double kAcceptedBrakingShare = 0.25;
// Out of a lane that ends a change is forced: only an overlap stops it. Handed to the
// LaneChangePolicy as its braking thresholds astride the line (safe and abort), and as the abort
// threshold of any change out of a dead end.
constexpr double kForcedBraking = 1000.0;  // m/s^2
// Shortest lane-change path (m), whatever the speed.
constexpr double kMinPathLength = 30.0;
// Below this speed (m/s) the wander shrinks in proportion: crawling drivers do not weave.
constexpr double kFullWanderSpeed = 15.0;
// A change held astride the line goes on once nothing in the target lane is closer (m).
constexpr double kHoldClearance = 1.0;
// Gain (1/s) of the speed adaptation towards a gap: a relative speed reached in a few seconds.
constexpr double kSpeedGain = 0.5;
// Acceleration (m/s^2) at least used to match the target lane's speed for a mandatory change.
constexpr double kMergeAccel = 1.5;
// A merging driver matches the speed of a target-lane leader within this range (m).
constexpr double kMatchRange = 60.0;
// Courtesy to a neighbour about to enter the lane only when it is at most this much slower (m/s).
constexpr double kCourtesySpeedDifference = 5.0;
// Lateral clearance kept from the lane edges while wandering or drifting (m).
constexpr double kEdgeClearance = 0.15;

// Lowest lateral-acceleration limit (m/s^2) handed to the lane-change path and its tracking.
constexpr double kMinLateralAccel = 0.6;

double Clamp01(double x) { return std::clamp(x, 0.0, 1.0); }

// Following a leader as people do: the ACC model (IDM + CAH, idm.h), with Kesting et al.'s
// coolness; lane changes are judged with it too (PolicyParams::gap_coolness).
constexpr double kCoolness = 0.99;
double FollowLeader(const IdmParams& p, double v, double gap, double v_lead, double a_lead) {
  return AccAcceleration(p, v, gap, v_lead, a_lead, kCoolness);
}

// The nearest vehicle ahead of (behind) vehicle `self` in `target` whose centre is not in
// `own`: the world lists a vehicle astride a line in both lanes, but one centred in the own lane
// is an own-lane neighbour, not part of the target lane's gap.
Neighbor TargetNeighbor(const World& world, std::size_t self, int target, int own, bool ahead) {
  const World::Vehicle& me = world.vehicle(self);
  const double half = 0.5 * me.shape.length;
  Neighbor n = ahead ? world.Leader(self, target) : world.Follower(self, target);
  for (int skips = 0; skips < 4 && n.exists(); ++skips) {
    const World::Vehicle& o = world.vehicle(static_cast<std::size_t>(n.index));
    if (o.pose.lane_id != own) return n;
    const double o_half = 0.5 * o.shape.length;
    Neighbor next = ahead ? world.LeaderAt(target, o.pose.s, o_half, n.index)
                          : world.FollowerAt(target, o.pose.s, o_half, n.index);
    if (next.exists()) {
      const World::Vehicle& x = world.vehicle(static_cast<std::size_t>(next.index));
      next.gap = ahead ? (x.pose.s - 0.5 * x.shape.length) - (me.pose.s + half)
                       : (me.pose.s - half) - (x.pose.s + 0.5 * x.shape.length);
    }
    n = next;
  }
  return n;
}

// Braking for the end of a lane as drivers on a ramp do: late, at the deceleration that stops at
// the line once it reaches a share of the comfortable one, rather than IDM's stationary
// obstacle, which slows a merging vehicle from 200 m away to a crawl it then cannot merge from.
double StopAtLine(const IdmParams& p, double v, double gap) {
  if (gap < kCloseToLine) return IdmAcceleration(p, v, gap, 0.0);
  const double needed = v * v / (2.0 * (gap - 0.5 * kCloseToLine));
  return needed < std::max(kLateBrakingShare * p.b, kLateBrakingMin) ? kInf : -needed;
}

double FollowNeighbor(const World& world, const IdmParams& p, double v, const Neighbor& n) {
  if (!n.exists()) return IdmAcceleration(p, v, kInf, 0.0);
  return FollowLeader(p, v, n.gap, n.speed,
                      world.vehicle(static_cast<std::size_t>(n.index)).state.accel);
}

}  // namespace

// The lane graph the routes need, derived once from the road.
struct HumanDriver::Topology {
  struct Node {
    bool exists = false;
    LaneKind kind = LaneKind::kMain;
    double s_begin = 0, s_end = 0;
    int successor = 0, predecessor = 0;
    // It is an off-ramp or leads into one.
    bool leads_to_exit = false;
    // Where a mainline driver in this lane must have left it: the end of the chain of lanes it
    // continues into, or the start of the off-ramp it leads to. +inf on main lanes.
    double mainline_deadline = kInf;
    bool dead_end = false;  // the chain ends there (no off-ramp): the driver has to stop
  };
  const Road* road = nullptr;
  std::vector<Node> nodes;  // by lane id
  double offramp_begin = kInf;
  double upstream_end = 0;  // where traffic enters the road (Road::s_begin)
  double offramp_centre = 0;
  double main_right_centre = 0;  // centre offset of the rightmost main lane
  double lane_width = 3.66;

  const Node& operator[](int id) const {
    static const Node kNone;
    return id > 0 && id < static_cast<int>(nodes.size()) ? nodes[static_cast<std::size_t>(id)]
                                                         : kNone;
  }

  static std::shared_ptr<const Topology> Build(const Road& road) {
    auto t = std::make_shared<Topology>();
    t->road = &road;
    const std::vector<Lane>& lanes = road.lanes();
    if (lanes.empty()) return t;
    t->nodes.resize(static_cast<std::size_t>(lanes.back().id) + 1);
    t->lane_width = lanes.front().width(lanes.front().s_begin);
    t->upstream_end = road.s_begin();
    int rightmost_main = 0;
    for (const Lane& l : lanes) {
      Node& n = t->nodes[static_cast<std::size_t>(l.id)];
      n.exists = true;
      n.kind = l.kind;
      n.s_begin = l.s_begin;
      n.s_end = l.s_end;
      if (l.kind == LaneKind::kMain) rightmost_main = l.id;
      if (l.kind == LaneKind::kOffRamp && l.s_begin < t->offramp_begin) {
        t->offramp_begin = l.s_begin;
        t->offramp_centre = l.centre_offset(l.s_begin);
      }
    }
    if (rightmost_main > 0) {
      const Lane& l = road.lane(rightmost_main);
      t->main_right_centre = l.centre_offset(l.s_begin);
    }
    for (const Lane& a : lanes) {
      for (const Lane& b : lanes) {
        if (a.id == b.id || std::abs(b.s_begin - a.s_end) > kJoinTolerance) continue;
        if (std::abs(b.centre_offset(b.s_begin) - a.centre_offset(a.s_end)) <
            0.25 * a.width(a.s_end)) {
          t->nodes[static_cast<std::size_t>(a.id)].successor = b.id;
          t->nodes[static_cast<std::size_t>(b.id)].predecessor = a.id;
        }
      }
    }
    for (const Lane& l : lanes) {
      Node& n = t->nodes[static_cast<std::size_t>(l.id)];
      if (l.kind == LaneKind::kMain) continue;
      int id = l.id;
      for (std::size_t hops = 0; hops <= lanes.size(); ++hops) {
        const Node& m = t->nodes[static_cast<std::size_t>(id)];
        if (m.kind == LaneKind::kOffRamp) {
          n.leads_to_exit = true;
          n.mainline_deadline = m.s_begin;
          break;
        }
        if (m.successor == 0) {
          n.mainline_deadline = m.s_end;
          n.dead_end = true;
          break;
        }
        id = m.successor;
      }
    }
    return t;
  }
};

// What the route asks of a driver in its current lane.
struct HumanDriver::Need {
  int direction = 0;        // -1 left, +1 right, 0 nothing to do
  int changes = 0;          // lane changes still needed
  double remaining = kInf;  // m from the front to the deadline
  double urgency = 0;       // [0, 1]
  bool active = false;      // a mandatory change is wanted now
  bool dead_end = false;    // the driver must stop at stop_s while still in the lane
  double stop_s = kInf;
};

double SpeedCap::Speed(double t) const {
  // Two incommensurate sinusoids: a slow, irregular swing rather than a clean period.
  const double w = kTwoPi / spec.wave_period_s;
  const double wave = 0.7 * std::sin(w * t + phase) + 0.3 * std::sin(2.33 * w * t + 2.3 * phase);
  return spec.speed + spec.wave_amplitude * wave;
}

void Validate(const HumanDriverParams& p) {
  Validate(p.policy);
  Validate(p.mobil);
  const auto positive = [](double v, const char* name) {
    CheckArgument(std::isfinite(v) && v > 0, name, "must be positive and finite");
  };
  positive(p.desired_speed_factor, "desired_speed_factor");
  positive(p.lane_change_duration_s, "lane_change_duration_s");
  positive(p.wander_period_s, "wander_period_s");
  positive(p.decision_interval_s, "decision_interval_s");
  CheckArgument(std::isfinite(p.choice_scale) && p.choice_scale >= 0, "choice_scale",
                "must be >= 0");
  positive(p.max_preparation_s, "max_preparation_s");
  positive(p.mandatory_distance_m, "mandatory_distance_m");
  CheckArgument(std::isfinite(p.wander_amplitude_m) && p.wander_amplitude_m >= 0,
                "wander_amplitude_m", "must be >= 0");
  CheckArgument(std::isfinite(p.wander_phase), "wander_phase", "must be finite");
  CheckArgument(std::isfinite(p.lane_offset_m) && std::fabs(p.lane_offset_m) <= 1.5,
                "lane_offset_m", "must be within 1.5 m of the lane centre");
  CheckArgument(std::isfinite(p.cooldown_s) && p.cooldown_s >= 0, "cooldown_s", "must be >= 0");
  CheckArgument(p.decision_offset_s >= 0 && p.decision_offset_s < p.decision_interval_s,
                "decision_offset_s", "must be in [0, decision_interval_s)");
}

HumanDriverParams DrawHumanDriverParams(const DriverPopulation& population, double free_flow_speed,
                                        VehicleClass vehicle_class, double lane_width,
                                        std::mt19937_64& rng) {
  // One draw per statement: the order of draws is part of the determinism contract.
  HumanDriverParams h;
  IdmParams& idm = h.policy.idm;
  double factor = population.desired_speed_factor.Sample(rng);
  idm.T = population.time_gap_s.Sample(rng);
  idm.s0 = population.jam_distance_m.Sample(rng);
  idm.a = population.max_accel.Sample(rng);
  idm.b = population.comfortable_decel.Sample(rng);
  idm.delta = population.idm_delta;
  h.mobil.politeness = population.politeness.Sample(rng);
  h.mobil.threshold = population.change_threshold.Sample(rng);
  h.mobil.bias_right = population.bias_right;
  h.mobil.safe_braking = population.safe_braking;
  h.policy.safe_braking = population.safe_braking;
  // Once moving over, people rarely turn back: only when the follower would have to brake about
  // twice as hard as they accept at the start.
  h.policy.abort_braking = 2.0 * population.safe_braking;
  h.policy.gap_coolness = kCoolness;
  h.policy.min_lead_gap = population.min_lead_gap_m.Sample(rng);
  h.policy.min_lag_gap = population.min_lag_gap_m.Sample(rng);
  double duration = population.lane_change_duration_s.Sample(rng);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const double amplitude_scale = 0.5 + unit(rng);
  const double period_scale = 0.7 + 0.7 * unit(rng);
  h.wander_phase = kTwoPi * unit(rng);
  h.decision_offset_s = h.decision_interval_s * unit(rng) * 0.999;
  h.cooldown_s = 4.0 + 5.0 * unit(rng);
  h.max_preparation_s = 2.0 + 3.0 * unit(rng);

  switch (vehicle_class) {
    case VehicleClass::kTruck:
      factor *= population.truck_speed_factor;
      idm.T *= 1.2;
      idm.s0 += 1.0;
      idm.a *= 0.6;
      duration *= 1.2;
      break;
    case VehicleClass::kMotorcycle:
      idm.a *= 1.3;
      break;
    case VehicleClass::kAuto:
      break;
  }
  idm.v0 = std::max(5.0, free_flow_speed * factor);
  h.desired_speed_factor = factor;
  h.lane_change_duration_s = duration;
  h.policy.path.min_duration = duration;
  // The floor keeps steering authority: the policy clamps the curvature to this limit, and with
  // the 0.1 m/s^2 of a 10 s change a vehicle cannot take out its heading at the end and drifts
  // on into the next lane. The duration still sets the path length (min_duration).
  h.policy.path.max_lateral_accel =
      std::max(kMinLateralAccel, 4.0 * lane_width / (duration * duration));
  // Drawn last and only when the population has one, so that populations without it draw
  // exactly as before.
  if (population.lane_offset_sd_m > 0) {
    const double mean = population.lane_offset_mean_m, sd = population.lane_offset_sd_m;
    h.lane_offset_m = Distribution::Normal(mean, sd, mean - 2 * sd, mean + 2 * sd).Sample(rng);
  } else {
    h.lane_offset_m = population.lane_offset_mean_m;
  }
  h.wander_amplitude_m = population.wander_amplitude_m * amplitude_scale;
  h.wander_period_s = population.wander_period_s * period_scale;
  if (vehicle_class == VehicleClass::kTruck) {
    h.mobil.threshold = std::max(0.0, h.mobil.threshold + population.truck_threshold_extra);
  }
  if (population.change_choice_scale > 0) {
    h.choice_scale = population.change_choice_scale;
    h.choice_seed = rng();
  }
  return h;
}

HumanDriver::HumanDriver(const HumanDriverParams& params, HumanRoute route,
                         std::optional<SpeedCap> cap)
    : params_(params), route_(route), cap_(std::move(cap)) {
  Validate(params_);
}

HumanDriver::~HumanDriver() = default;

HumanDriver::HumanDriver(const HumanDriver& o)
    : Driver(o),
      params_(o.params_),
      route_(o.route_),
      cap_(o.cap_),
      topo_(o.topo_),
      phase_(o.phase_),
      last_lane_(o.last_lane_),
      next_decision_t_(o.next_decision_t_),
      cooldown_until_(o.cooldown_until_),
      mandatory_ready_t_(o.mandatory_ready_t_),
      reason_(o.reason_),
      direction_(o.direction_),
      origin_(o.origin_),
      target_(o.target_),
      prepare_start_t_(o.prepare_start_t_),
      execute_start_t_(o.execute_start_t_),
      next_review_t_(o.next_review_t_),
      stuck_since_(o.stuck_since_),
      started_(o.started_),
      crossed_(o.crossed_),
      aborted_(o.aborted_),
      holding_(o.holding_),
      hold_d_(o.hold_d_),
      events_(o.events_) {
  if (o.change_) change_.reset(static_cast<LaneChangePolicy*>(o.change_->Clone().release()));
}

std::unique_ptr<Driver> HumanDriver::Clone() const { return std::make_unique<HumanDriver>(*this); }

void HumanDriver::TakeEvents(std::vector<LaneChangeEvent>* out) {
  out->insert(out->end(), events_.begin(), events_.end());
  events_.clear();
}

const HumanDriver::Topology& HumanDriver::Topo(const Road& road) {
  if (!topo_ || topo_->road != &road) {
    topo_ = Topology::Build(road);
    if (route_.exit && !std::isfinite(topo_->offramp_begin)) route_.exit = false;
  }
  return *topo_;
}

double HumanDriver::DesiredSpeed(double s, double t) const {
  const double v0 = params_.policy.idm.v0;
  if (!cap_) return v0;
  const BottleneckSpec& b = cap_->spec;
  const double cap = std::max(1.0, cap_->Speed(t) * params_.desired_speed_factor);
  if (cap >= v0 || s > b.s_end || s < b.s_begin - b.approach) return v0;
  if (s >= b.s_begin) return cap;
  // Over the approach the desired speed falls as at constant deceleration (v^2 linear in s).
  const double w = b.approach > 0 ? (b.s_begin - s) / b.approach : 0.0;
  return std::sqrt(cap * cap + (v0 * v0 - cap * cap) * w);
}

double HumanDriver::Wander(double t, double speed) const {
  const double w = kTwoPi / params_.wander_period_s;
  const double phi = params_.wander_phase;
  return params_.lane_offset_m +
         params_.wander_amplitude_m * std::min(1.0, speed / kFullWanderSpeed) *
             (0.85 * std::sin(w * t + phi) + 0.15 * std::sin(2.7 * w * t + 2.0 * phi + 1.0));
}

HumanDriver::Need HumanDriver::ComputeNeed(const World& world, std::size_t self, int lane) {
  const Topology& topo = *topo_;
  const World::Vehicle& me = world.vehicle(self);
  const Topology::Node& node = topo[lane];
  const double s_front = me.pose.s + 0.5 * me.shape.length;
  const Lane& l = world.road().lane(lane);
  const double centre = l.centre_offset(me.pose.s);
  Need need;
  if (!route_.exit) {
    if (node.kind == LaneKind::kMain) return need;
    if (node.kind == LaneKind::kOffRamp) {  // carried onto the off-ramp: it is an exit now
      route_.exit = true;
      return need;
    }
    need.direction = -1;
    need.changes = std::max(
        1, static_cast<int>(std::lround((topo.main_right_centre - centre) / topo.lane_width)));
    // Measured to the last point the change can start from: its centre must be across first.
    need.remaining = node.mainline_deadline - s_front - 0.5 * Manoeuvre(me.state.speed);
    need.dead_end = node.dead_end;
    need.stop_s = node.mainline_deadline - kWaitBeforeEnd;
    need.active = true;  // ramp drivers merge as soon as they find a gap
  } else {
    if (node.kind != LaneKind::kMain) return need;  // on the way to the off-ramp
    if (s_front > topo.offramp_begin) {             // past the diverge: the exit is missed
      route_.exit = false;
      return need;
    }
    need.direction = +1;
    need.changes = std::max(
        1, static_cast<int>(std::lround((centre - topo.offramp_centre) / topo.lane_width)));
    // The auxiliary lane must last the whole last change (it ends at the off-ramp's start).
    need.remaining = topo.offramp_begin - s_front - Manoeuvre(me.state.speed);
    need.active = need.remaining < 1.5 * need.changes * params_.mandatory_distance_m;
  }
  need.urgency = Clamp01(1.0 - std::max(0.0, need.remaining - 10.0) /
                                   (need.changes * params_.mandatory_distance_m));
  return need;
}

double HumanDriver::Manoeuvre(double speed) const {
  return std::max(kMinPathLength, speed * params_.lane_change_duration_s);
}

bool HumanDriver::Allowed(int target, double s, double speed) const {
  const Topology::Node& t = (*topo_)[target];
  // The target lane must last for the manoeuvre: the policy turns back when it ends under it.
  const double room = Manoeuvre(speed);
  if (!t.exists || !(s >= t.s_begin && s + room < t.s_end)) return false;
  if (t.kind == LaneKind::kMain) return true;
  // The auxiliary lane is a way to the off-ramp; nobody enters an on-ramp or crosses the gore
  // into an off-ramp.
  return t.kind == LaneKind::kAuxiliary && route_.exit && t.leads_to_exit;
}

double HumanDriver::FollowAccel(const World& world, std::size_t self, int lane,
                                const IdmParams& idm, const Need& need) const {
  const World::Vehicle& me = world.vehicle(self);
  const Road& road = world.road();
  const double v = me.state.speed;
  const double s = me.pose.s;
  const double half = 0.5 * me.shape.length;
  double a = FollowNeighbor(world, idm, v, world.Leader(self, lane));
  const Topology::Node& node = (*topo_)[lane];
  if (node.successor != 0 && node.s_end - s < kLookBeyondEnd) {
    const Neighbor n = world.LeaderAt(node.successor, s, half, static_cast<int>(self));
    if (n.exists()) a = std::min(a, FollowNeighbor(world, idm, v, n));
  }
  const int other = me.pose.other_lane_id;
  if (other != 0 && other != lane) {
    a = std::min(a, FollowNeighbor(world, idm, v, world.Leader(self, other)));
  }
  // Neighbours ahead about to enter this lane: full reaction once their footprint is in it, a
  // bounded, anticipating one while they only drift towards it (courtesy to a merging vehicle).
  for (int side = -1; side <= 1; side += 2) {
    const std::optional<int> adj = side < 0 ? road.LeftOf(lane, s) : road.RightOf(lane, s);
    if (!adj) continue;
    const Neighbor n = world.Leader(self, *adj);
    if (!n.exists() || n.gap > 80.0) continue;
    const RoadPose& op = world.vehicle(static_cast<std::size_t>(n.index)).pose;
    if (op.other_lane_id == lane) {
      a = std::min(a, FollowNeighbor(world, idm, v, n));
      continue;
    }
    // Towards this lane is right (negative d) for a neighbour on the left.
    const double offset = side < 0 ? -op.d_centre : op.d_centre;
    const double speed = side < 0 ? -op.v_lat : op.v_lat;
    const double heading = side < 0 ? -op.heading_rel : op.heading_rel;
    if (n.gap <= 0.0) continue;
    // Zipper merging: a vehicle stopped at the end of a lane that ends beside this one is let
    // in, easing off so that a gap opens in front.
    const Topology::Node& adj_node = (*topo_)[*adj];
    if (adj_node.dead_end && n.speed < kMinChangeSpeed &&
        adj_node.s_end - op.s < kWaitBeforeEnd + kZipperReach) {
      // Held back as if it were kZipperGap further back, so that the gap opening in front is
      // one the merging driver takes (not just this driver's own jam distance).
      const double limit = -idm.b * (kZipperBraking + params_.mobil.politeness);
      Neighbor room = n;
      room.gap -= kZipperGap;
      a = std::min(a, std::max(FollowNeighbor(world, idm, v, room), limit));
      continue;
    }
    if (offset < 0.6 * kIntrusionOffset) continue;
    if (speed > kIntrusionSpeed || heading > kIntrusionHeading) {
      // Moving over into this lane: followed like a leader (it soon is one).
      a = std::min(a, FollowNeighbor(world, idm, v, n));
    } else if (offset > kIntrusionOffset && n.speed > v - kCourtesySpeedDifference) {
      // Waiting at the line: a little room, as courtesy. Making room only works for one moving
      // at about the same speed; a much slower one (at the end of a ramp) is passed.
      const double limit = -idm.b * params_.mobil.politeness;
      a = std::min(a, std::max(FollowNeighbor(world, idm, v, n), limit));
    }
  }
  if (need.dead_end) a = std::min(a, StopAtLine(idm, v, need.stop_s - (s + half)));
  return a;
}

double HumanDriver::LateralRoom(const World& world, std::size_t self, int lane) const {
  const World::Vehicle& me = world.vehicle(self);
  const double w = world.road().lane(lane).width(me.pose.s);
  return std::max(0.0, 0.5 * (w - me.shape.width) - kEdgeClearance);
}

double HumanDriver::Steer(const World& world, std::size_t self, int lane, double offset) const {
  const World::Vehicle& me = world.vehicle(self);
  const Road& road = world.road();
  const Lane& l = road.lane(lane);
  const double s = me.pose.s + LookaheadDistance(params_.policy.pure_pursuit, me.state.speed);
  return PurePursuitCurvatureTo(me.state,
                                road.reference().ToCartesian({s, l.centre_offset(s) + offset}));
}

bool HumanDriver::ContestedFromBeyond(const World& world, std::size_t self, int target) const {
  // A driver checks the lane beyond its target too: two vehicles moving into the same lane from
  // both sides side by side is the conflict a glance over the shoulder avoids.
  const World::Vehicle& me = world.vehicle(self);
  const Road& road = world.road();
  const std::optional<int> beyond =
      direction_ < 0 ? road.LeftOf(target, me.pose.s) : road.RightOf(target, me.pose.s);
  if (!beyond) return false;
  const auto moving_in = [&](const Neighbor& n) {
    if (!n.exists() || n.gap > kContestGap) return false;
    const RoadPose& op = world.vehicle(static_cast<std::size_t>(n.index)).pose;
    if (op.other_lane_id == target) return true;
    // Towards the target is right (negative d) for a vehicle beyond it on the left.
    const double offset = direction_ < 0 ? -op.d_centre : op.d_centre;
    const double speed = direction_ < 0 ? -op.v_lat : op.v_lat;
    const double heading = direction_ < 0 ? -op.heading_rel : op.heading_rel;
    return offset > 0.6 * kIntrusionOffset || speed > 0.6 * kIntrusionSpeed ||
           heading > kIntrusionHeading;
  };
  return moving_in(world.Leader(self, *beyond)) || moving_in(world.Follower(self, *beyond));
}

MobilResult HumanDriver::Mobil(const World& world, std::size_t self, int lane, int target,
                               const IdmParams& idm) const {
  const World::Vehicle& me = world.vehicle(self);
  const auto seen = [](const Neighbor& n) {
    return MobilNeighbor{.exists = n.exists(), .gap = n.gap, .speed = n.speed};
  };
  MobilScene scene;
  scene.speed = me.state.speed;
  scene.length = me.shape.length;
  scene.leader = seen(world.Leader(self, lane));
  scene.follower = seen(world.Follower(self, lane));
  scene.target_leader = seen(world.Leader(self, target));
  scene.target_follower = seen(world.Follower(self, target));
  const MobilAccelerations acc = MobilAccelerationsOf(idm, scene);
  // The discrete choice weighs a lane as calibration/lane_choice.h read real drivers.
  return EvaluateMobil(
      params_.mobil,
      params_.choice_scale > 0 ? WithBrakingFloor(acc, params_.mobil.safe_braking) : acc,
      target < lane);
}

double HumanDriver::ChoiceUniform(double t) const {
  // SplitMix64 of the seed and the decision's time in ms: a fresh uniform per decision that
  // does not depend on how often the driver was asked before, or on which clone asks.
  std::uint64_t z = params_.choice_seed +
                    0x9E3779B97F4A7C15ULL * static_cast<std::uint64_t>(std::llround(t * 1000.0));
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  z ^= z >> 31;
  return static_cast<double>(z >> 11) * 0x1.0p-53;
}

void HumanDriver::Decide(const World& world, std::size_t self, int lane, double t,
                         const Need& need) {
  const World::Vehicle& me = world.vehicle(self);
  const Road& road = world.road();
  const double s = me.pose.s;
  const auto start = [&](LaneChangeReason reason, int direction, int target) {
    phase_ = HumanPhase::kPreparing;
    reason_ = reason;
    direction_ = direction;
    origin_ = lane;
    target_ = target;
    prepare_start_t_ = t;
    next_review_t_ = t + kReviewInterval;
    started_ = crossed_ = aborted_ = false;
    change_.reset();
  };
  // Just past the upstream end the traffic about to enter behind is not on the road yet: no
  // change is judged before it is (upstream of the section the lane was given).
  if (s < kNoChangeZone) return;
  if (need.active && need.direction != 0) {
    if (t < mandatory_ready_t_) return;
    const std::optional<int> target =
        need.direction < 0 ? road.LeftOf(lane, s) : road.RightOf(lane, s);
    if (target && Allowed(*target, s, me.state.speed))
      start(LaneChangeReason::kMandatory, need.direction, *target);
    return;  // a mandatory need overrides discretionary wishes
  }
  if (t < cooldown_until_ || (*topo_)[lane].kind != LaneKind::kMain) return;
  IdmParams idm = params_.policy.idm;
  idm.v0 = DesiredSpeed(s + 0.5 * me.shape.length, t);
  int best = 0;
  double best_incentive = 0.0;
  // The discrete choice: lane k with probability exp(I_k / s) / (1 + sum_j exp(I_j / s)).
  double weight_sum = 1.0;  // keeping the lane: exp(0)
  std::array<double, 2> weight{};
  for (int direction = -1; direction <= 1; direction += 2) {
    if (route_.exit && direction < 0) continue;  // an exiting driver does not move away from it
    const std::optional<int> target = direction < 0 ? road.LeftOf(lane, s) : road.RightOf(lane, s);
    if (!target || (*topo_)[*target].kind != LaneKind::kMain ||
        !Allowed(*target, s, me.state.speed)) {
      continue;
    }
    // Safety is left to the preparation: a driver who wants the lane waits for its gap.
    const MobilResult r = Mobil(world, self, lane, *target, idm);
    if (params_.choice_scale > 0) {
      // Capped: past e^30 the lane is taken for sure, and the sum stays finite.
      weight[direction < 0 ? 0 : 1] = std::exp(std::min(r.incentive / params_.choice_scale, 30.0));
      weight_sum += weight[direction < 0 ? 0 : 1];
    } else if (r.incentive > best_incentive) {
      best_incentive = r.incentive;
      best = direction;
    }
  }
  if (params_.choice_scale > 0) {
    double u = ChoiceUniform(t) * weight_sum - 1.0;  // below 0: keep the lane
    if (u >= 0) best = u < weight[0] ? -1 : 1;
  }
  if (best != 0) {
    const std::optional<int> target = best < 0 ? road.LeftOf(lane, s) : road.RightOf(lane, s);
    start(LaneChangeReason::kDiscretionary, best, *target);
  }
}

PolicyParams HumanDriver::EffectiveParams(double urgency) const {
  PolicyParams p = params_.policy;
  const double shrink = 1.0 - 0.7 * std::min(urgency, 1.0);
  p.min_lead_gap *= shrink;
  p.min_lag_gap *= shrink;
  // The braking a change may cost (estimated with IDM + CAH, milder than MOBIL's plain IDM):
  // mild for a change of lane by choice, up to the population's safe_braking at a deadline.
  p.safe_braking *= kAcceptedBrakingShare + (1.0 - kAcceptedBrakingShare) * urgency;
  p.abort_braking = std::max(p.abort_braking, 2.0 * p.safe_braking);
  return p;
}

void HumanDriver::Emit(LaneChangeEvent::Type type, double t) {
  events_.push_back({type, reason_, origin_, target_, t});
}

void HumanDriver::EndChange(double t, bool aborted) {
  phase_ = HumanPhase::kKeeping;
  holding_ = false;
  change_.reset();
  cooldown_until_ = t + (aborted ? 0.5 : 1.0) * params_.cooldown_s;
  mandatory_ready_t_ = t + kMandatoryPause;
}

Control HumanDriver::Keep(const World& world, std::size_t self, int lane, double t, double accel,
                          double extra_offset) const {
  const double room = LateralRoom(world, self, lane);
  const double offset =
      std::clamp(Wander(t, world.vehicle(self).state.speed) + extra_offset, -room, room);
  return {accel, Steer(world, self, lane, offset)};
}

Control HumanDriver::Prepare(const World& world, std::size_t self, int lane, double t,
                             const IdmParams& idm, const Need& need) {
  const World::Vehicle& me = world.vehicle(self);
  const Road& road = world.road();
  const double s = me.pose.s;
  const double keep_accel = FollowAccel(world, self, lane, idm, need);
  const auto give_up = [&](double cooldown_share) {
    phase_ = HumanPhase::kKeeping;
    change_.reset();
    cooldown_until_ = t + cooldown_share * params_.cooldown_s;
    return Keep(world, self, lane, t, keep_accel, 0.0);
  };
  // The lane id changes along a chain (on-ramp -> auxiliary); the side is what counts.
  const std::optional<int> target = direction_ < 0 ? road.LeftOf(lane, s) : road.RightOf(lane, s);
  if (!target || !Allowed(*target, s, me.state.speed)) return give_up(0.0);
  origin_ = lane;
  target_ = *target;
  double urgency = 0.0;
  if (reason_ == LaneChangeReason::kMandatory) {
    if (!need.active || need.direction != direction_) return give_up(0.0);
    urgency = need.urgency;
    // Stuck at the end of a lane, a driver takes ever tighter gaps (forcing its way in).
    if (need.dead_end && me.state.speed < kMinChangeSpeed &&
        need.remaining < kWaitBeforeEnd + 5.0) {
      if (stuck_since_ < 0) stuck_since_ = t;
      urgency += std::min(kMaxForcing, (t - stuck_since_) / kForcingTime);
    } else {
      stuck_since_ = -1.0;
    }
  } else if (t >= next_review_t_) {
    next_review_t_ = t + kReviewInterval;
    // A chosen lane (the discrete choice) rarely has a positive incentive, threshold included:
    // its driver waits out its patience instead.
    if (t - prepare_start_t_ > params_.max_preparation_s ||
        (params_.choice_scale <= 0 && Mobil(world, self, lane, *target, idm).incentive <= 0.0)) {
      return give_up(0.5);
    }
  }

  PolicyParams p = EffectiveParams(urgency);
  p.idm.v0 = idm.v0;
  Neighbor lead = TargetNeighbor(world, self, *target, lane, true);
  Neighbor lag = TargetNeighbor(world, self, *target, lane, false);
  // Near its start the target lane's traffic still sits in the lane feeding it.
  const Topology::Node& tn = (*topo_)[*target];
  if (tn.predecessor != 0 && s - tn.s_begin < 100.0) {
    const Neighbor f =
        world.FollowerAt(tn.predecessor, s, 0.5 * me.shape.length, static_cast<int>(self));
    if (f.exists() && (!lag.exists() || f.gap < lag.gap)) lag = f;
  }
  const double v = me.state.speed;
  // Gap acceptance judges the braking the change costs with the model the drivers follow with
  // (IDM + CAH, gap_coolness), as the policy then does on the neighbours it sees: plain IDM asks
  // -12 m/s^2 of a follower 40 m behind closing at 9 m/s, where 1 m/s^2 does, and no ramp vehicle
  // would ever merge. The lag may still be in the lane that feeds the target lane, which the policy
  // does not see. lag_cost: the braking of a follower `gap` behind this vehicle, coming at `speed`.
  const auto lag_cost = [&](double speed, double gap, double v_self, double a_self) {
    return LaneChangeCost(p.idm, speed, gap, v_self, a_self, p.gap_coolness);
  };
  const bool lead_short =
      lead.exists() &&
      (lead.gap < p.min_lead_gap ||
       LaneChangeCost(p.idm, v, lead.gap, lead.speed,
                      world.vehicle(static_cast<std::size_t>(lead.index)).state.accel,
                      p.gap_coolness) < -p.safe_braking);
  bool lag_short = lag.exists() &&
                   (lag.gap < p.min_lag_gap ||
                    lag_cost(lag.speed, lag.gap, me.pose.v_long, me.state.accel) < -p.safe_braking);
  // Behind the upstream end the traffic about to enter is not on the road yet. With nobody seen
  // in a target lane that starts there, for a change by choice, its next arrival is taken to enter
  // at the end at that lane's speed (its vehicle ahead, else the free-flow speed: this driver's
  // desired speed over its own factor): otherwise a driver just past the end takes a gap that a
  // fast entering vehicle closes before either can react. A mandatory change (an on-ramp merging
  // near the end, as on I-80) is left to its urgency: judged this way its queue stalls (i80-dense
  // fell from 16 to 10 m/s).
  if (reason_ == LaneChangeReason::kDiscretionary && !lag.exists() &&
      std::fabs(tn.s_begin - topo_->upstream_end) < kJoinTolerance) {
    const double unseen_gap = (s - 0.5 * me.shape.length) - tn.s_begin;
    const double lane_speed = lead.exists() ? lead.speed : idm.v0 / params_.desired_speed_factor;
    const double entry_speed = std::max(v, lane_speed);
    lag_short = unseen_gap < p.min_lag_gap ||
                lag_cost(entry_speed, unseen_gap, me.pose.v_long, me.state.accel) < -p.safe_braking;
  }
  // Out of a dead end the policy holds the vehicle behind its own-lane leader until the centre
  // is across: behind a slower vehicle queued at the end it would stop astride and block both
  // lanes, so it needs room to get across first.
  bool boxed_in = false;
  if (need.dead_end) {
    const Neighbor own = world.Leader(self, lane);
    // The footprint must be out of the lane before it reaches a slower vehicle queued ahead:
    // at least half the path (where the centre crosses), and whatever it closes in on it during
    // the manoeuvre.
    if (own.exists() && own.speed < v + 0.5) {
      const double crossing = 0.5 * Manoeuvre(std::max(v, kMinChangeSpeed));
      const double closing = std::max(0.0, v - own.speed) * params_.lane_change_duration_s;
      boxed_in = own.speed < 2.0 * kMinChangeSpeed &&
                 own.gap < std::max(crossing, closing) + kMinOriginGap;
    }
  }
  const bool acceptable =
      !lead_short && !lag_short && !boxed_in && !ContestedFromBeyond(world, self, *target);
  const double hard_end = need.stop_s + kWaitBeforeEnd - kStopMargin;
  const bool at_hard_end = need.dead_end && hard_end - (s + 0.5 * me.shape.length) < kCloseToLine;
  if (acceptable && need.dead_end && v < kMinChangeSpeed && !at_hard_end) {
    // Roll into the last stretch before the end to reach a speed the change can start from,
    // if the gap will still be there then: the lag closes in while the vehicle speeds up.
    const double roll_time = (kMinChangeSpeed - v) / kMergeAccel;
    const bool lasts =
        !lag.exists() ||
        lag_cost(lag.speed, lag.gap - (lag.speed - 0.5 * (v + kMinChangeSpeed)) * roll_time,
                 kMinChangeSpeed, 0.0) >= -p.safe_braking;
    if (lasts) {
      Need roll = need;
      roll.stop_s = hard_end;
      IdmParams go = idm;
      go.a = std::max(idm.a, kMergeAccel);
      return Keep(world, self, lane, t, FollowAccel(world, self, lane, go, roll), 0.0);
    }
  } else if (acceptable) {
    // The gap is fine as the driver sees it; the policy applies the same gaps and braking
    // criteria (and aborts by them) on the neighbours it sees.
    const LateralIntent intent = direction_ < 0 ? LateralIntent::kLeft : LateralIntent::kRight;
    PolicyParams handed = p;
    // Out of a lane that ends there is nothing to turn back to: only an overlap holds the change
    // (Hold), braking does not (turning back, the vehicle would stop astride at the end).
    if (need.dead_end) handed.abort_braking = kForcedBraking;
    // In slow traffic the path radius v^2 / a_lat is a few metres: a longer path keeps the
    // heading gentle, as people change lanes over tens of metres even when crawling.
    handed.path.min_duration =
        std::max(handed.path.min_duration, kMinPathLength / std::max(v, 1.0));
    change_ = std::make_unique<LaneChangePolicy>(handed, intent, SpeedVariant::kKeep);
    const Control c = change_->Act(world, self, t);
    // The policy picks its lanes from the pose; it must be the change this driver decided.
    if (change_->phase() == LaneChangePhase::kChanging && change_->target_lane() == *target) {
      phase_ = HumanPhase::kExecuting;
      started_ = true;
      execute_start_t_ = t;
      Emit(LaneChangeEvent::Type::kStarted, t);
      return {ChangeAccel(world, self, lane, idm, LaneChangePhase::kChanging, c.accel),
              c.curvature};
    }
    change_.reset();
  }

  // Waiting: shape the speed to the gap and drift towards the dividing line. The adaptation is
  // a relative speed to the target lane, not a stop: gaps slide past until one fits.
  const double b = idm.b;
  const double floor = -b * (0.2 + 0.8 * urgency);
  double accel = keep_accel;
  const bool lag_blocks = lag_short || (lag.exists() && lag.gap < p.min_lag_gap + 1.0);
  if (reason_ == LaneChangeReason::kDiscretionary) {
    // A discretionary wish does not change the speed: the driver waits for the gap to come.
  } else if (lead_short) {
    if (lead.gap > 0.0) {
      // Just ahead in the target lane: follow it as if it were the leader.
      accel = std::min(accel, std::max(IdmAcceleration(idm, v, lead.gap, lead.speed), floor));
    } else {
      // Alongside: fall back behind it, faster as the deadline nears.
      const double fall_back = lead.speed - (1.0 + 2.0 * urgency);
      accel = std::min(accel, std::max(kSpeedGain * (fall_back - v), floor));
    }
  } else if (lag_blocks && lag.speed < v - 0.5) {
    // Pull ahead of the slower one as far as the own lane and the target lane's leader
    // allow; when they do not, keep the lane-keeping speed (never brake for the pull).
    IdmParams fast = idm;
    fast.v0 = idm.v0 + params_.policy.speed_delta;
    double pull = FollowAccel(world, self, lane, fast, need);
    if (lead.exists()) pull = std::min(pull, IdmAcceleration(fast, v, lead.gap, lead.speed));
    accel = std::max(accel, pull);
  } else {
    // Match the target lane's speed (a merging driver may exceed its own desired speed a little
    // to do so): a faster lag vehicle then passes and leaves a gap one can take.
    const double target_speed = lead.exists() && lead.gap < kMatchRange ? lead.speed
                                : lag.exists()                          ? lag.speed
                                                                        : idm.v0;
    IdmParams match = idm;
    match.v0 = std::clamp(target_speed, idm.v0, idm.v0 + params_.policy.speed_delta);
    // On an acceleration lane people accelerate harder than they cruise.
    match.a = std::max(idm.a, kMergeAccel);
    accel = FollowAccel(world, self, lane, match, need);
  }
  // Edging towards the line while moving; queued at a standstill a vehicle stays in its lane,
  // where it does not block the one behind that is merging past it.
  const double room = LateralRoom(world, self, lane);
  const double drift =
      std::min(room, 0.15 + 0.25 * (t - prepare_start_t_)) * std::min(1.0, v / kFullWanderSpeed);
  return Keep(world, self, lane, t, accel, direction_ < 0 ? drift : -drift);
}

double HumanDriver::ChangeAccel(const World& world, std::size_t self, int lane,
                                const IdmParams& idm, LaneChangePhase phase,
                                double policy_accel) const {
  // The policy's IDM over-brakes for cut-ins as plain IDM does; the same leaders followed with
  // the CAH blend give the human response. Turning back from an abort, a vehicle alongside in
  // the lane being left is avoided by steering, not braking: only leaders ahead there count.
  const World::Vehicle& me = world.vehicle(self);
  const double v = me.state.speed;
  double accel = policy_accel;
  if (phase == LaneChangePhase::kChanging || phase == LaneChangePhase::kAborting) {
    const bool changing = phase == LaneChangePhase::kChanging;
    const int destination = changing ? target_ : origin_;
    const int departure = changing ? origin_ : target_;
    // The leader in the lane being left binds only while it is close: the vehicle is out of
    // that lane before it reaches one further ahead (a queue at the end of a ramp).
    double human = FollowNeighbor(world, idm, v, world.Leader(self, destination));
    const Neighbor back = world.Leader(self, departure);
    // Only leaders ahead bind in lanes being left or touched: one alongside (a negative gap) is
    // cleared by steering on, and braking for it would lock both in place.
    // "Close": within a second of travel or the comfortable stopping distance to it.
    const double closing = back.exists() ? std::max(0.0, v - back.speed) : 0.0;
    const bool near = back.exists() && back.gap > 0.0 &&
                      back.gap < kMinOriginGap + std::max(kOriginWatchTime * v,
                                                          closing * closing / (2.0 * idm.b));
    const bool in_departure = lane == departure || me.pose.other_lane_id == departure;
    if (near && (!changing || in_departure)) {
      human = std::min(human, FollowNeighbor(world, idm, v, back));
    }
    // Past the destination (an overshoot) the lane holding the centre binds too.
    if (lane != destination && lane != departure) {
      human = std::min(human, FollowNeighbor(world, idm, v, world.Leader(self, lane)));
    }
    const int other = me.pose.other_lane_id;
    if (other != 0 && other != destination && other != departure) {
      const Neighbor touched = world.Leader(self, other);
      if (touched.exists() && touched.gap > 0.0) {
        human = std::min(human, FollowNeighbor(world, idm, v, touched));
      }
    }
    accel = human;
  }
  // The policy's v0 is the one of the start; a cap reached during the change still applies.
  return std::min(accel, IdmAcceleration(idm, v, kInf, 0.0));
}

Control HumanDriver::Hold(const World& world, std::size_t self, double t, const IdmParams& idm) {
  // Astride the line out of a lane that ends: neither back (the lane ends, and the queue in it
  // would lock with the vehicle) nor on (a vehicle is alongside). The target lane's traffic sees
  // the footprint in its lane and yields; once nothing overlaps, the change goes on.
  const World::Vehicle& me = world.vehicle(self);
  const double v = me.state.speed;
  const Neighbor lead = TargetNeighbor(world, self, target_, origin_, true);
  const Neighbor lag = TargetNeighbor(world, self, target_, origin_, false);
  const bool clear =
      (!lead.exists() || lead.gap > kHoldClearance) && (!lag.exists() || lag.gap > kHoldClearance);
  if (clear && me.pose.lane_id == target_) {
    // Already across: what is left is lane keeping in the target lane.
    if (!crossed_) {
      crossed_ = true;
      Emit(LaneChangeEvent::Type::kCompleted, t);
    }
    EndChange(t, false);
    return Keep(world, self, target_, t, FollowNeighbor(world, idm, v, lead), 0.0);
  }
  if (clear) {
    const LateralIntent intent = direction_ < 0 ? LateralIntent::kLeft : LateralIntent::kRight;
    PolicyParams handed = EffectiveParams(1.0);
    handed.idm.v0 = idm.v0;
    handed.safe_braking = kForcedBraking;
    handed.abort_braking = kForcedBraking;
    handed.path.min_duration =
        std::max(handed.path.min_duration, kMinPathLength / std::max(v, 1.0));
    change_ = std::make_unique<LaneChangePolicy>(handed, intent, SpeedVariant::kKeep);
    const Control c = change_->Act(world, self, t);
    if (change_->phase() == LaneChangePhase::kChanging && change_->target_lane() == target_) {
      holding_ = false;
      return {ChangeAccel(world, self, me.pose.lane_id, idm, LaneChangePhase::kChanging, c.accel),
              c.curvature};
    }
  }
  double accel =
      std::min(FollowNeighbor(world, idm, v, world.Leader(self, origin_)),
               lead.exists() && lead.gap > 0.0 ? FollowNeighbor(world, idm, v, lead) : kInf);
  if (lead.exists() && lead.gap <= 0.0) {
    // Alongside ahead: fall back behind it.
    accel = std::min(accel, std::max(kSpeedGain * (lead.speed - 2.0 - v), -idm.b));
  }
  const Lane& o = world.road().lane(origin_);
  const double offset = hold_d_ - o.centre_offset(me.pose.s);
  return {std::min(accel, IdmAcceleration(idm, v, kInf, 0.0)), Steer(world, self, origin_, offset)};
}

Control HumanDriver::Execute(const World& world, std::size_t self, int lane, double t,
                             const IdmParams& idm) {
  if (holding_) return Hold(world, self, t, idm);
  Control c = change_->Act(world, self, t);
  const LaneChangePhase phase = change_->phase();
  if (phase == LaneChangePhase::kAborting && !crossed_ && (*topo_)[origin_].dead_end &&
      !route_.exit) {
    holding_ = true;
    hold_d_ = world.vehicle(self).pose.d;
    return Hold(world, self, t, idm);
  }
  if (!crossed_ && !aborted_ && lane == target_) {
    crossed_ = true;
    Emit(LaneChangeEvent::Type::kCompleted, t);
  }
  if (phase == LaneChangePhase::kAborting && !aborted_ && !crossed_) {
    aborted_ = true;
    Emit(LaneChangeEvent::Type::kAborted, t);
  }
  c.accel = ChangeAccel(world, self, lane, idm, phase, c.accel);
  if (phase == LaneChangePhase::kDone || phase == LaneChangePhase::kWaiting) {
    EndChange(t, aborted_);
  }
  return c;
}

Control HumanDriver::Act(const World& world, std::size_t self, double t) {
  const World::Vehicle& me = world.vehicle(self);
  const Road& road = world.road();
  Topo(road);
  int lane = me.pose.lane_id;
  if (lane == 0) lane = last_lane_;  // off the lane strips for a moment: keep to the last one
  if (lane == 0 || !road.HasLane(lane)) {
    lane = road.LaneAt(std::max(0.0, me.pose.s), me.pose.d).value_or(0);
  }
  Control c;
  if (lane == 0) {
    // Nowhere near a lane (a precondition of the scene failed): brake, wheels straight.
    c = {-params_.policy.idm.b, 0.0};
  } else {
    last_lane_ = lane;
    IdmParams idm = params_.policy.idm;
    idm.v0 = DesiredSpeed(me.pose.s + 0.5 * me.shape.length, t);
    const Need need = ComputeNeed(world, self, lane);
    if (next_decision_t_ < 0) next_decision_t_ = t + params_.decision_offset_s;
    if (phase_ == HumanPhase::kExecuting) {
      c = Execute(world, self, lane, t, idm);
    } else {
      if (phase_ == HumanPhase::kKeeping && t + 1e-9 >= next_decision_t_) {
        while (next_decision_t_ <= t + 1e-9) next_decision_t_ += params_.decision_interval_s;
        Decide(world, self, lane, t, need);
      }
      c = phase_ == HumanPhase::kPreparing
              ? Prepare(world, self, lane, t, idm, need)
              : Keep(world, self, lane, t, FollowAccel(world, self, lane, idm, need), 0.0);
    }
  }
  if (!std::isfinite(c.accel) || !std::isfinite(c.curvature)) {
    throw SimulationError("vehicle " + std::to_string(me.id) + ": human driver produced a " +
                          "non-finite control at t = " + std::to_string(t) + " s (lane " +
                          std::to_string(lane) + ")");
  }
  return c;
}

}  // namespace mpdm
