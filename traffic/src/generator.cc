#include "mpdm/traffic/generator.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <limits>
#include <memory>
#include <numbers>
#include <random>
#include <set>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "mpdm/common/error.h"
#include "mpdm/common/units.h"
#include "mpdm/forward_sim/collision.h"
#include "mpdm/forward_sim/simulator.h"
#include "mpdm/policies/idm.h"
#include "mpdm/traffic/human_driver.h"

namespace mpdm {
namespace {

constexpr double kDt = kNgsimFrameSeconds;
constexpr double kNoTimeHeadway = 9999.99;  // NGSIM's value for "no headway"
constexpr double kStoppedFtPerS = 0.1;
// Global frame: a state-plane-like origin (ft) and the direction of travel, -30 degrees.
constexpr double kGlobalOriginX = 6451000.0;
constexpr double kGlobalOriginY = 1873000.0;
constexpr double kGlobalHeading = -std::numbers::pi / 6.0;
// A vehicle off every lane strip for this long (s) has left the road and is taken out.
constexpr double kOffRoadLimit = 3.0;
// Entry gap acceptance: at most this share of the comfortable deceleration at entry, at a speed
// at most this much (m/s) below the speed ahead.
constexpr double kEntryBrakingShare = 0.25;
constexpr double kEntrySlack = 0.0;
// On-ramp traffic enters slower than the mainline.
constexpr double kRampEntrySpeedFactor = 0.7;

double Round3(double v) { return std::nearbyint(v * 1000.0) / 1000.0; }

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
  if (u < spec.motorcycle_share) {
    p.vehicle_class = VehicleClass::kMotorcycle;
  } else if (u < spec.motorcycle_share + spec.truck_share && entry.lane != 1) {
    p.vehicle_class = VehicleClass::kTruck;  // trucks keep out of lane 1 (HOV / passing)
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

void CheckOptions(const GeneratorOptions& o) {
  CheckArgument(std::isfinite(o.minutes) && o.minutes > 0, "minutes", "must be positive");
  CheckArgument(std::isfinite(o.warmup_s) && o.warmup_s >= 0, "warmup_s", "must be >= 0");
  CheckArgument(o.collision_check_interval >= 1, "collision_check_interval", "must be >= 1");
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

GlobalPoint GlobalFromLocal(double local_x_ft, double local_y_ft) {
  // Local_X grows to the right of the direction of travel.
  const double c = std::cos(kGlobalHeading), s = std::sin(kGlobalHeading);
  return {kGlobalOriginX + local_y_ft * c + local_x_ft * s,
          kGlobalOriginY + local_y_ft * s - local_x_ft * c};
}

GeneratedTraffic GenerateTraffic(const ScenarioSpec& spec, const GeneratorOptions& options) {
  Validate(spec);
  CheckOptions(options);
  const auto wall_start = std::chrono::steady_clock::now();
  std::mt19937_64 rng = MakeRng(spec.name, options.seed, 1);
  std::mt19937_64 noise_rng = MakeRng(spec.name, options.seed, 2);

  const Road road = Road::FromSpec(spec.road);
  const double road_length = spec.road.length;
  std::optional<SpeedCap> cap;
  if (spec.bottleneck) {
    std::uniform_real_distribution<double> angle(0.0, 2.0 * std::numbers::pi);
    cap = SpeedCap{*spec.bottleneck, angle(rng)};
  }

  // Entries: every main lane, and the on-ramps, at the upstream end.
  std::vector<Entry> entries;
  const int n_main = spec.road.main_lanes;
  double weight_sum = 0;
  for (int k = 1; k <= n_main; ++k) weight_sum += std::max(0, k - (n_main - 2));
  int n_ramps = 0;
  for (const Lane& l : road.lanes()) {
    if (l.kind == LaneKind::kOnRamp && l.s_begin == 0.0) ++n_ramps;
  }
  for (const Lane& l : road.lanes()) {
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
    e.next_arrival = DrawHeadway(e.rate, spec.min_headway_s, rng);
    entries.push_back(std::move(e));
  }

  const DriverPopulation& population = options.population;
  Simulator sim(World(&road, {}), {}, SimulationOptions{kDt});
  GeneratedTraffic out;
  out.scenario = spec.name;
  out.table.source = "generated " + spec.name + " seed " + std::to_string(options.seed);
  out.table.locations = {spec.location};
  out.table.present.fill(true);

  const long warmup_steps = std::lround(options.warmup_s / kDt);
  const long record_steps = std::max(1L, std::lround(options.minutes * 60.0 / kDt));
  const long total_steps = warmup_steps + record_steps;
  const double total_s = total_steps * kDt;
  const double lane_width = spec.road.lane_width;
  out.table.rows.reserve(static_cast<std::size_t>(record_steps) * 64);

  std::vector<VehicleInfo> info(1);  // by vehicle id; ids start at 1
  std::vector<LaneChangeEvent> events;
  std::set<std::pair<std::int64_t, std::int64_t>> touching;
  std::vector<std::vector<std::pair<double, int>>> by_lane(
      static_cast<std::size_t>(road.lanes().back().id) + 1);
  std::vector<double> local_y(0);
  std::normal_distribution<double> gauss(0.0, 1.0);
  const double noise_x_ft = population.noise_lateral_m * kMetersToFeet;
  const double noise_y_ft = population.noise_longitudinal_m * kMetersToFeet;
  double speed_sum = 0;

  for (long step = 1; step <= total_steps; ++step) {
    const bool recording = step > warmup_steps;
    TrafficCounters& c = recording ? out.recorded : out.warmup;
    const double t = sim.time();

    // Arrivals up to now, then at most one entry per lane and step.
    for (Entry& e : entries) {
      while (e.next_arrival <= t + 1e-9) {
        e.queue.push_back(DrawVehicle(spec, population, e, lane_width, e.next_arrival, rng));
        ++c.arrived;
        e.next_arrival += DrawHeadway(e.rate, spec.min_headway_s, rng);
      }
      if (e.queue.empty()) continue;
      const auto id = static_cast<std::int64_t>(info.size());
      if (!TrySpawn(e, road, cap, id, sim)) continue;
      const Pending& p = e.queue.front();
      info.push_back({p.route.exit, p.vehicle_class, 0.0});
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
      auto& driver = static_cast<HumanDriver&>(sim.driver(i));
      if (driver.has_events()) driver.TakeEvents(&events);
    }
    for (const LaneChangeEvent& e : events) CountEvent(e, road, c);
    events.clear();

    if (step % options.collision_check_interval == 0) {
      std::set<std::pair<std::int64_t, std::int64_t>> now;
      for (const auto& [a, b] : FindCollisions(world)) {
        std::int64_t ia = world.vehicle(static_cast<std::size_t>(a)).id;
        std::int64_t ib = world.vehicle(static_cast<std::size_t>(b)).id;
        if (ia > ib) std::swap(ia, ib);
        if (!touching.contains({ia, ib})) ++c.collisions;
        now.insert({ia, ib});
      }
      touching = std::move(now);
    }

    // Departures: at the downstream end, and vehicles that left the lanes.
    for (std::size_t k = world.size(); k-- > 0;) {
      const World::Vehicle& v = world.vehicle(k);
      VehicleInfo& vi = info[static_cast<std::size_t>(v.id)];
      const bool at_end = v.pose.s + 0.5 * v.shape.length >= road_length;
      vi.off_road_s = v.pose.lane_id == 0 ? vi.off_road_s + kDt : 0.0;
      if (at_end) {
        const bool offramp =
            v.pose.lane_id != 0 && road.lane(v.pose.lane_id).kind == LaneKind::kOffRamp;
        ++c.exited;
        if (offramp) ++c.exited_offramp;
        if (vi.routed_exit && !offramp) ++c.missed_exits;
        if (!vi.routed_exit && offramp) ++c.forced_exits;
        sim.RemoveVehicle(k);
      } else if (vi.off_road_s > kOffRoadLimit) {
        ++c.removed_off_road;
        sim.RemoveVehicle(k);
      }
    }

    if (recording) {
      const std::int64_t frame = step - warmup_steps;
      const World& w = sim.world();
      for (auto& l : by_lane) l.clear();
      const std::size_t first_row = out.table.rows.size();
      local_y.resize(w.size());
      for (std::size_t i = 0; i < w.size(); ++i) {
        const World::Vehicle& v = w.vehicle(i);
        NgsimRow r;
        r.vehicle_id = v.id;
        r.frame_id = frame;
        r.global_time_ms = kGlobalTimeEpochMs + 100 * frame;
        const double lx = -v.pose.d * kMetersToFeet + noise_x_ft * gauss(noise_rng);
        const double ly =
            (v.pose.s + 0.5 * v.shape.length) * kMetersToFeet + noise_y_ft * gauss(noise_rng);
        r.local_x = Round3(lx);
        r.local_y = Round3(ly);
        local_y[i] = r.local_y;
        const GlobalPoint g = GlobalFromLocal(r.local_x, r.local_y);
        r.global_x = Round3(g.x);
        r.global_y = Round3(g.y);
        r.length = Round3(v.shape.length * kMetersToFeet);
        r.width = Round3(v.shape.width * kMetersToFeet);
        r.vehicle_class =
            static_cast<std::int32_t>(info[static_cast<std::size_t>(v.id)].vehicle_class);
        r.velocity = Round3(v.state.speed * kMetersToFeet);
        r.acceleration = Round3(v.state.accel * kMetersToFeet);
        r.lane_id = v.pose.lane_id;
        r.time_headway = kNoTimeHeadway;
        r.direction = spec.direction;
        r.location = 0;
        out.table.rows.push_back(r);
        by_lane[static_cast<std::size_t>(std::max(0, v.pose.lane_id))].push_back(
            {v.pose.s, static_cast<int>(i)});
        speed_sum += v.state.speed;
        out.vehicle_km += v.state.speed * kDt / 1000.0;
      }
      for (std::size_t lane = 1; lane < by_lane.size(); ++lane) {
        auto& order = by_lane[lane];
        std::sort(order.begin(), order.end());
        for (std::size_t k = 0; k < order.size(); ++k) {
          const auto i = static_cast<std::size_t>(order[k].second);
          NgsimRow& r = out.table.rows[first_row + i];
          if (k > 0) r.following = w.vehicle(static_cast<std::size_t>(order[k - 1].second)).id;
          if (k + 1 < order.size()) {
            const auto j = static_cast<std::size_t>(order[k + 1].second);
            r.preceding = w.vehicle(j).id;
            r.space_headway = Round3(local_y[j] - local_y[i]);
            if (r.velocity >= kStoppedFtPerS) {
              r.time_headway = Round3(r.space_headway / r.velocity);
            }
          }
        }
      }
    }
    if (options.progress && step % 10 == 0) options.progress(step * kDt, total_s);
  }

  for (const Entry& e : entries) out.never_entered += static_cast<long>(e.queue.size());
  // Total_Frames, and the count of distinct vehicles.
  std::vector<std::int32_t> frames(info.size(), 0);
  for (const NgsimRow& r : out.table.rows) ++frames[static_cast<std::size_t>(r.vehicle_id)];
  for (NgsimRow& r : out.table.rows)
    r.total_frames = frames[static_cast<std::size_t>(r.vehicle_id)];
  out.recorded_vehicles = std::count_if(frames.begin(), frames.end(), [](int n) { return n > 0; });
  out.simulated_s = total_s;
  out.recorded_s = record_steps * kDt;
  out.mean_speed_mps =
      out.table.rows.empty() ? 0.0 : speed_sum / static_cast<double>(out.table.rows.size());
  out.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  return out;
}

}  // namespace mpdm
