#include "mpdm/traffic/traffic_simulation.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <numbers>
#include <optional>
#include <random>
#include <set>
#include <string>

#include "mpdm/common/error.h"
#include "mpdm/common/units.h"
#include "mpdm/forward_sim/collision.h"
#include "mpdm/policies/idm.h"

namespace mpdm {

namespace {

constexpr double kDt = kFrameSeconds;
// A vehicle off every lane strip for this long (s) has left the road and is taken out.
constexpr double kOffRoadLimit = 3.0;
// Entry gap acceptance: at most this share of the comfortable deceleration at entry, at a speed
// at most this much (m/s) below the speed ahead.
constexpr double kEntryBrakingShare = 0.25;
constexpr double kEntrySlack = 0.0;
// On-ramp traffic enters slower than the mainline.
constexpr double kRampEntrySpeedFactor = 0.7;

// FNV-1a: a stable hash of the scenario name for the seed (std::hash is not portable).
std::uint64_t Fnv1a(const std::string& s) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : s) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return h;
}

std::mt19937_64 MakeRng(const std::string& name, std::uint64_t seed, std::uint32_t stream) {
  const std::uint64_t h = Fnv1a(name);
  std::seed_seq seq{static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32),
                    static_cast<std::uint32_t>(h), static_cast<std::uint32_t>(h >> 32), stream};
  return std::mt19937_64(seq);
}

struct Pending {
  double arrival_t = 0;
  VehicleClass vehicle_class = VehicleClass::kAuto;
  VehicleShape shape;
  VehicleLimits limits;
  HumanDriverParams params;
  HumanRoute route;
};

struct Entry {
  int lane = 0;
  bool onramp = false;
  double rate = 0;              // veh/s
  double exit_probability = 0;  // of an arrival here
  double next_arrival = 0;      // s
  std::deque<Pending> queue;
};

struct VehicleInfo {
  bool routed_exit = false;
  VehicleClass vehicle_class = VehicleClass::kAuto;
  double off_road_s = 0;
  // The last lane it was on: a vehicle that reached the end of the road within the step may
  // already be past its lane's end (lane 0), and it left by that lane.
  int last_lane = 0;
};

// Arrival process of one lane: shifted exponential headways with the demanded mean.
double DrawHeadway(double rate, double min_headway, std::mt19937_64& rng) {
  const double mean = 1.0 / rate;
  const double shift = std::min(min_headway, 0.9 * mean);
  std::exponential_distribution<double> tail(1.0 / (mean - shift));
  return shift + tail(rng);
}

Pending DrawVehicle(const ScenarioSpec& spec, const DriverPopulation& population,
                    const Entry& entry, double lane_width, double t, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  Pending p;
  p.arrival_t = t;
  const double u = unit(rng);
  // Trucks keep out of lane 1 (HOV / passing), so the other entries carry lane 1's share too:
  // truck_share is of all vehicles, as the recordings count it.
  const double lane_flow = spec.mainline_inflow;
  const double all_flow = spec.road.main_lanes * lane_flow + spec.onramp_inflow;
  const double truck_flow = all_flow - lane_flow;
  const double truck_p = truck_flow > 0 ? std::min(1.0 - spec.motorcycle_share,
                                                   spec.truck_share * all_flow / truck_flow)
                                        : 0.0;
  if (u < spec.motorcycle_share) {
    p.vehicle_class = VehicleClass::kMotorcycle;
  } else if (u < spec.motorcycle_share + truck_p && entry.lane != 1) {
    p.vehicle_class = VehicleClass::kTruck;
  }
  switch (p.vehicle_class) {
    case VehicleClass::kMotorcycle:
      p.shape.length = Distribution::Normal(2.2, 0.15, 1.8, 2.6).Sample(rng);
      p.shape.width = 0.9;
      break;
    case VehicleClass::kTruck:
      p.shape.length = Distribution::Normal(13.0, 3.0, 8.0, 20.0).Sample(rng);
      p.shape.width = 2.5;
      p.limits.max_accel = 2.0;
      p.limits.max_decel = 7.0;
      break;
    case VehicleClass::kAuto:
      p.shape.length = Distribution::Normal(4.7, 0.45, 3.6, 6.2).Sample(rng);
      p.shape.width = Distribution::Normal(1.85, 0.1, 1.55, 2.1).Sample(rng);
      break;
  }
  p.params =
      DrawHumanDriverParams(population, spec.free_flow_speed, p.vehicle_class, lane_width, rng);
  p.route.from_ramp = entry.onramp;
  p.route.exit = unit(rng) < entry.exit_probability;
  return p;
}

// Tries to put the first queued vehicle of `entry` on the road; true when it entered.
bool TrySpawn(Entry& entry, const Road& road, const std::optional<SpeedCap>& cap, std::int64_t id,
              Simulator& sim) {
  const Pending& p = entry.queue.front();
  const World& world = sim.world();
  const double half = 0.5 * p.shape.length;
  const double s = half + 0.05;  // rear just inside the section
  const IdmParams& idm = p.params.policy.idm;
  double v = idm.v0 * (entry.onramp ? kRampEntrySpeedFactor : 1.0);
  const Neighbor behind = world.FollowerAt(entry.lane, s, half, -1);
  if (behind.exists() && behind.gap < 1.0) return false;
  const Neighbor ahead = world.LeaderAt(entry.lane, s, half, -1);
  if (ahead.exists()) {
    if (ahead.gap < idm.s0) return false;
    // The fastest entry speed (in 1 m/s steps) for which the gap ahead costs little braking:
    // traffic arrives at the speed the upstream road allows, adapted to the vehicle ahead,
    // without packing into a jam that the upstream end keeps feeding.
    const double limit = -kEntryBrakingShare * idm.b;
    // Not slower than the vehicle ahead: entering behind one that itself entered slowly would
    // otherwise ratchet the entry speed down into a jam of the boundary's own making.
    const double lowest = std::min(ahead.speed, v) - kEntrySlack;
    while (IdmAcceleration(idm, v, ahead.gap, ahead.speed) < limit) {
      v -= 1.0;
      if (v < lowest) return false;
    }
    v = std::max(0.0, v);
  }
  const Lane& lane = road.lane(entry.lane);
  World::Vehicle vehicle;
  vehicle.id = id;
  vehicle.shape = p.shape;
  vehicle.limits = p.limits;
  const Eigen::Vector2d xy = road.reference().ToCartesian({s, lane.centre_offset(s)});
  vehicle.state.x = xy.x();
  vehicle.state.y = xy.y();
  vehicle.state.heading = road.reference().HeadingAt(s);
  vehicle.state.speed = std::max(0.0, v);
  sim.AddVehicle(vehicle, std::make_unique<HumanDriver>(p.params, p.route, cap));
  return true;
}

void CountEvent(const LaneChangeEvent& e, const Road& road, TrafficCounters& c) {
  const bool mandatory = e.reason == LaneChangeReason::kMandatory;
  switch (e.type) {
    case LaneChangeEvent::Type::kStarted:
      ++c.lane_changes_started;
      ++(mandatory ? c.mandatory_started : c.discretionary_started);
      break;
    case LaneChangeEvent::Type::kCompleted:
      ++c.lane_changes_completed;
      ++(mandatory ? c.mandatory_completed : c.discretionary_completed);
      if (road.IsMain(e.from_lane) && road.IsMain(e.to_lane)) ++c.main_lane_changes_completed;
      break;
    case LaneChangeEvent::Type::kAborted:
      ++c.lane_changes_aborted;
      break;
  }
}

}  // namespace

std::mt19937_64 MakeTrafficRng(const std::string& name, std::uint64_t seed, std::uint32_t stream) {
  return MakeRng(name, seed, stream);
}

struct TrafficSimulation::Impl {
  Impl(const ScenarioSpec& s, std::uint64_t seed, DriverPopulation p, int interval)
      : spec(s),
        population(std::move(p)),
        collision_check_interval(interval),
        rng(MakeRng(s.name, seed, 1)),
        road(Road::FromSpec(s.road)),
        sim(World(&road, {}), {}, SimulationOptions{kDt}) {}

  ScenarioSpec spec;
  DriverPopulation population;
  int collision_check_interval;
  std::mt19937_64 rng;
  Road road;
  Simulator sim;
  std::optional<SpeedCap> cap;
  std::vector<Entry> entries;
  std::vector<VehicleInfo> info = std::vector<VehicleInfo>(1);  // by id; ids start at 1
  std::vector<LaneChangeEvent> events;
  std::set<std::pair<std::int64_t, std::int64_t>> touching;
  std::vector<std::pair<std::int64_t, std::int64_t>> new_collisions;
  std::vector<std::int64_t> departed;
  long step = 0;
};

TrafficSimulation::TrafficSimulation(const ScenarioSpec& spec, std::uint64_t seed,
                                     DriverPopulation population, int collision_check_interval) {
  Validate(spec);
  CheckArgument(collision_check_interval >= 1, "collision_check_interval", "must be >= 1");
  impl_ = std::make_unique<Impl>(spec, seed, std::move(population), collision_check_interval);
  Impl& m = *impl_;
  if (spec.bottleneck) {
    std::uniform_real_distribution<double> angle(0.0, 2.0 * std::numbers::pi);
    m.cap = SpeedCap{*spec.bottleneck, angle(m.rng)};
  }
  // Entries: every main lane, and the on-ramps, at the upstream end.
  const int n_main = spec.road.main_lanes;
  double weight_sum = 0;
  for (int k = 1; k <= n_main; ++k) weight_sum += std::max(0, k - (n_main - 2));
  int n_ramps = 0;
  for (const Lane& l : m.road.lanes()) {
    if (l.kind == LaneKind::kOnRamp && l.s_begin == 0.0) ++n_ramps;
  }
  for (const Lane& l : m.road.lanes()) {
    Entry e;
    e.lane = l.id;
    if (l.kind == LaneKind::kMain) {
      e.rate = spec.mainline_inflow / 3600.0;
      // Exits come from the two right lanes (weights 1 and 2): drivers bound for an off-ramp
      // keep right upstream of the section, which is too short to cross more lanes.
      const double w = std::max(0, l.id - (n_main - 2));
      e.exit_probability =
          weight_sum > 0 ? std::min(0.9, spec.exit_fraction * w * n_main / weight_sum) : 0.0;
    } else if (l.kind == LaneKind::kOnRamp && l.s_begin == 0.0) {
      e.onramp = true;
      e.rate = spec.onramp_inflow / 3600.0 / n_ramps;
      e.exit_probability = spec.exit_fraction;
    } else {
      continue;
    }
    if (e.rate <= 0) continue;
    e.next_arrival = DrawHeadway(e.rate, spec.min_headway_s, m.rng);
    m.entries.push_back(std::move(e));
  }
}

TrafficSimulation::~TrafficSimulation() = default;

const Road& TrafficSimulation::road() const { return impl_->road; }
const World& TrafficSimulation::world() const { return impl_->sim.world(); }
Simulator& TrafficSimulation::simulator() { return impl_->sim; }
double TrafficSimulation::time() const { return impl_->sim.time(); }
const ScenarioSpec& TrafficSimulation::scenario() const { return impl_->spec; }
const std::vector<std::pair<std::int64_t, std::int64_t>>& TrafficSimulation::new_collisions()
    const {
  return impl_->new_collisions;
}
const std::vector<std::int64_t>& TrafficSimulation::departed() const { return impl_->departed; }

VehicleClass TrafficSimulation::vehicle_class(std::int64_t id) const {
  CheckArgument(id >= 1 && static_cast<std::size_t>(id) < impl_->info.size(), "vehicle id",
                "unknown: " + std::to_string(id));
  return impl_->info[static_cast<std::size_t>(id)].vehicle_class;
}

long TrafficSimulation::queued() const {
  long n = 0;
  for (const Entry& e : impl_->entries) n += static_cast<long>(e.queue.size());
  return n;
}

void TrafficSimulation::SetDriver(std::int64_t id, std::unique_ptr<Driver> driver) {
  CheckArgument(driver != nullptr, "SetDriver", "driver must not be null");
  const int i = impl_->sim.world().IndexOf(id);
  CheckArgument(i >= 0, "SetDriver", "vehicle " + std::to_string(id) + " is not on the road");
  // Simulator has no setter: swap by removing and re-adding with the same state.
  World::Vehicle v = impl_->sim.world().vehicle(static_cast<std::size_t>(i));
  impl_->sim.RemoveVehicle(static_cast<std::size_t>(i));
  impl_->sim.AddVehicle(v, std::move(driver));
}

void TrafficSimulation::Step(TrafficCounters& c) {
  Impl& m = *impl_;
  Simulator& sim = m.sim;
  const Road& road = m.road;
  const double t = sim.time();
  ++m.step;
  m.new_collisions.clear();
  m.departed.clear();

  // Arrivals up to now, then at most one entry per lane and step.
  for (Entry& e : m.entries) {
    while (e.next_arrival <= t + 1e-9) {
      e.queue.push_back(
          DrawVehicle(m.spec, m.population, e, m.spec.road.lane_width, e.next_arrival, m.rng));
      ++c.arrived;
      e.next_arrival += DrawHeadway(e.rate, m.spec.min_headway_s, m.rng);
    }
    if (e.queue.empty()) continue;
    const auto id = static_cast<std::int64_t>(m.info.size());
    if (!TrySpawn(e, road, m.cap, id, sim)) continue;
    const Pending& p = e.queue.front();
    m.info.push_back({p.route.exit, p.vehicle_class, 0.0});
    ++c.spawned;
    if (e.onramp) ++c.spawned_onramp;
    if (t - p.arrival_t > kDt + 1e-9) {
      ++c.delayed;
      c.delay_s += t - p.arrival_t;
    }
    e.queue.pop_front();
  }

  sim.Step();
  const World& world = sim.world();
  c.vehicle_steps += static_cast<long>(world.size());

  for (std::size_t i = 0; i < world.size(); ++i) {
    const VehicleState& st = world.vehicle(i).state;
    if (!std::isfinite(st.x) || !std::isfinite(st.y) || !std::isfinite(st.heading) ||
        !std::isfinite(st.speed)) {
      throw SimulationError("vehicle " + std::to_string(world.vehicle(i).id) +
                            ": non-finite state at t = " + std::to_string(sim.time()) + " s");
    }
    // Only human drivers report lane-change events (an ego handed to SetDriver does not).
    if (auto* human = dynamic_cast<HumanDriver*>(&sim.driver(i)); human && human->has_events()) {
      human->TakeEvents(&m.events);
    }
  }
  for (const LaneChangeEvent& e : m.events) CountEvent(e, road, c);
  m.events.clear();

  if (m.step % m.collision_check_interval == 0) {
    std::set<std::pair<std::int64_t, std::int64_t>> now;
    for (const auto& [a, b] : FindCollisions(world)) {
      std::int64_t ia = world.vehicle(static_cast<std::size_t>(a)).id;
      std::int64_t ib = world.vehicle(static_cast<std::size_t>(b)).id;
      if (ia > ib) std::swap(ia, ib);
      if (!m.touching.contains({ia, ib})) {
        ++c.collisions;
        m.new_collisions.emplace_back(ia, ib);
      }
      now.insert({ia, ib});
    }
    m.touching = std::move(now);
  }

  // Departures: at the downstream end, and vehicles that left the lanes.
  const double road_length = m.spec.road.length;
  for (std::size_t k = world.size(); k-- > 0;) {
    const World::Vehicle& v = world.vehicle(k);
    VehicleInfo& vi = m.info[static_cast<std::size_t>(v.id)];
    // The end of the road, or of an off-ramp that ends before it (a road extended downstream,
    // as the closed-loop evaluation's is).
    if (v.pose.lane_id != 0) vi.last_lane = v.pose.lane_id;
    const bool on_offramp = vi.last_lane != 0 && road.lane(vi.last_lane).kind == LaneKind::kOffRamp;
    const double end =
        on_offramp ? std::min(road_length, road.lane(vi.last_lane).s_end) : road_length;
    const bool at_end = v.pose.s + 0.5 * v.shape.length >= end;
    vi.off_road_s = v.pose.lane_id == 0 ? vi.off_road_s + kDt : 0.0;
    if (at_end) {
      ++c.exited;
      if (on_offramp) ++c.exited_offramp;
      if (vi.routed_exit && !on_offramp) ++c.missed_exits;
      if (!vi.routed_exit && on_offramp) ++c.forced_exits;
      m.departed.push_back(v.id);
      sim.RemoveVehicle(k);
    } else if (vi.off_road_s > kOffRoadLimit) {
      ++c.removed_off_road;
      m.departed.push_back(v.id);
      sim.RemoveVehicle(k);
    }
  }
}

}  // namespace mpdm
