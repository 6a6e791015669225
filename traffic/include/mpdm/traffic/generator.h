#pragma once
// The traffic generator: simulates a scenario (scenario.h) with human drivers (human_driver.h)
// and records it as an NGSIM trajectory table, in NGSIM's own conventions, so that everything
// downstream (recordings, lane-change events, VBIN samples) treats generated and real data alike.
//
// Demand: arrivals at the upstream end of every main lane and of the on-ramp form a shifted
// exponential process at the scenario's inflow; off-ramp-bound drivers come from the two right
// lanes and the ramp. An arrival enters only when the entry is safe: at the fastest speed (at
// most its desired speed, on the ramp 0.7 of it, never below the speed of the vehicle ahead) at
// which the gap ahead costs at most a quarter of its comfortable deceleration. Otherwise it
// waits in a queue and enters later (a delayed spawn). Demand still queued at the end is
// reported as never entered, never dropped silently. Vehicles leave when their front reaches the
// downstream end (of the main lanes or of the off-ramp).
//
// Output conventions (per row = vehicle and 10 Hz frame of the recorded period):
//   Vehicle_ID     unique per run, in order of entry (warm-up vehicles included)
//   Frame_ID       1 at the first recorded frame (the end of the warm-up), +1 per 0.1 s
//   Total_Frames   rows of this vehicle in the table
//   Global_Time    kGlobalTimeEpochMs + 100 * Frame_ID (ms)
//   Local_X        ft from the road's left edge to the vehicle centre (-d / 0.3048)
//   Local_Y        ft along the road to the FRONT centre ((s + length / 2) / 0.3048)
//   Global_X/Y     ft: the fixed affine map of (Local_X, Local_Y) in GlobalFromLocal()
//   v_Length/Width ft; v_Class 1 motorcycle, 2 auto, 3 truck
//   v_Vel, v_Acc   ft/s, ft/s^2 (the simulated speed and acceleration)
//   Lane_ID        the lane holding the centre (geometry of the simulated road; 0 off it)
//   Preceding / Following  ids of the nearest vehicles ahead / behind whose centres are in the
//                  same lane (0 none)
//   Space_Headway  ft, Local_Y(preceding) - Local_Y(self): front to front (0 without one)
//   Time_Headway   s, Space_Headway / v_Vel; 9999.99 without a preceding vehicle or when
//                  stopped (v_Vel < 0.1 ft/s)
//   Location       the scenario's location ("us-101-sim"); Direction its NGSIM code; the zone
//                  and movement columns 0, as on NGSIM's freeway sites (they would leak routes)
// Local_X and Local_Y carry white measurement noise of the population's noise_lateral_m /
// noise_longitudinal_m; Space_Headway is computed from the noisy values, as NGSIM's were. The
// simulation itself is noise-free.
//
// Deterministic: the same scenario, options and population give the same table, bit for bit
// (std::mt19937_64 seeded from the scenario name and the seed).

#include <cstdint>
#include <functional>
#include <string>

#include "mpdm/common/ngsim.h"
#include "mpdm/traffic/driver_population.h"
#include "mpdm/traffic/scenario.h"

namespace mpdm {

// 2005-06-15 07:50:00 PDT, the start of NGSIM's first US-101 period, in ms since the Unix epoch.
inline constexpr std::int64_t kGlobalTimeEpochMs = 1118847000000;

// The documented affine map from Local to Global coordinates (ft): a rotation by -30 degrees
// about the origin (the section's upstream left corner) placed at a fixed state-plane point,
// Global = origin + R * (Local_Y along the road, Local_X to its right).
struct GlobalPoint {
  double x = 0, y = 0;
};
GlobalPoint GlobalFromLocal(double local_x_ft, double local_y_ft);

struct GeneratorOptions {
  double minutes = 15.0;  // recorded duration, > 0
  std::uint64_t seed = 1;
  double warmup_s = 120.0;  // simulated before recording starts (fills the road), >= 0
  DriverPopulation population = DefaultPopulation();
  // Collisions are looked for every this many steps (>= 1).
  int collision_check_interval = 1;
  // Called about once per simulated second with (simulated s, total s to simulate).
  std::function<void(double, double)> progress;
};

// Counts over one period (the warm-up or the recorded one) of a run.
struct TrafficCounters {
  long arrived = 0;           // demand that arrived at the entries
  long spawned = 0;           // vehicles that entered the road
  long spawned_onramp = 0;    // ... of them from the on-ramp
  long delayed = 0;           // entered later than they arrived (the entry gap was not safe)
  double delay_s = 0;         // sum of those delays
  long exited = 0;            // left at a downstream end
  long exited_offramp = 0;    // ... of them via the off-ramp
  long missed_exits = 0;      // routed to the off-ramp, left on the mainline
  long forced_exits = 0;      // routed to the mainline, left on the off-ramp
  long removed_off_road = 0;  // removed after leaving the lanes (should be 0)
  // Lane changes of the human drivers, by event (see LaneChangeEvent).
  long lane_changes_started = 0;
  long lane_changes_completed = 0;
  long lane_changes_aborted = 0;
  long mandatory_started = 0, discretionary_started = 0;
  long mandatory_completed = 0, discretionary_completed = 0;
  long main_lane_changes_completed = 0;  // completed between two main lanes
  long collisions = 0;  // pairs of vehicles that started to overlap (each pair counted once)
  long vehicle_steps = 0;
};

struct GeneratedTraffic {
  NgsimTable table;
  std::string scenario;
  TrafficCounters warmup;      // during the warm-up
  TrafficCounters recorded;    // during the recorded period
  long never_entered = 0;      // demand still queued at the end of the run
  long recorded_vehicles = 0;  // distinct Vehicle_IDs in the table
  double simulated_s = 0;      // warm-up + recorded
  double recorded_s = 0;
  double wall_s = 0;          // wall-clock time of the run
  double mean_speed_mps = 0;  // over the recorded rows
  double vehicle_km = 0;      // driven during the recorded period
};

// Precondition: Validate(scenario) passes (InputError otherwise); options as documented
// (std::invalid_argument naming the field otherwise). A non-finite vehicle state stops the run
// with SimulationError naming the vehicle id.
GeneratedTraffic GenerateTraffic(const ScenarioSpec& scenario, const GeneratorOptions& options);

}  // namespace mpdm
