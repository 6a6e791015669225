#pragma once
// Highway scenarios for the traffic generator: a road section imitating an NGSIM site, the demand
// fed into it and an optional downstream bottleneck. The generator (generator.h) turns a scenario
// into NGSIM-format trajectories.
//
// Built-in scenarios (ScenarioNames()):
//   us101-{free,dense,congested}  US-101-like: 5 main lanes of 3.66 m over 640 m; on-ramp lane 7
//                                 at the start feeding the auxiliary lane 6, which becomes the
//                                 off-ramp lane 8 at the end (all three share the slot right of
//                                 lane 5, so ramp vehicles flow 7 -> 6 and exits take 6 -> 8).
//   i80-{free,dense,congested}    I-80-like: 6 main lanes over 500 m; an on-ramp lane 7 at the
//                                 start that ends, so its vehicles must merge left.
//   highd-{free,dense,congested}  highD-like: one direction of 3 main lanes of 3.75 m over 420 m,
//                                 straight, a fifth of the vehicles trucks; for the population
//                                 fitted to highD (traffic/data/population_highd.json).

#include <optional>
#include <string>
#include <vector>

#include "mpdm/common/road.h"

namespace mpdm {

// A stretch of road whose speed is capped, the cause of congestion: the queue behind it is the
// congested state that NGSIM recorded. The cap oscillates slowly in time, imitating the
// stop-and-go waves that arrive from further downstream, and each driver scales it by its own
// desired-speed factor.
struct BottleneckSpec {
  double s_begin = 0.0;         // m along the road; the cap holds on [s_begin, s_end]
  double s_end = 0.0;           // m
  double speed = 10.0;          // m/s, mean cap
  double wave_amplitude = 0.0;  // m/s: the cap swings by up to this much around `speed`
  double wave_period_s = 60.0;  // s, of the main oscillation
  double approach = 100.0;      // m before s_begin over which drivers slow down to the cap
};

struct ScenarioSpec {
  std::string name;               // "us101-dense"
  std::string description;        // one line, for `mpdm generate --list`
  std::string location;           // NGSIM Location written to the table: "us-101-sim", ...
  int direction = 0;              // NGSIM Direction code (1 EB, 2 NB, 3 WB, 4 SB)
  SyntheticRoadSpec road;         // road.location equals `location`
  double free_flow_speed = 28.0;  // m/s: the mean desired speed of cars
  double mainline_inflow = 1200;  // veh/h per main lane at the upstream end
  double onramp_inflow = 0;       // veh/h in total over the on-ramp lanes
  double exit_fraction = 0;       // share of vehicles routed to the off-ramp (0 without one)
  double truck_share = 0.03;      // share of trucks (not in lane 1, the HOV / passing lane)
  double motorcycle_share = 0.005;
  // Shortest headway between consecutive arrivals in one lane (s): arrivals are a shifted
  // exponential process, the usual model of freeway headways.
  double min_headway_s = 0.8;
  std::optional<BottleneckSpec> bottleneck;
  // The stretch a recording sees, [observed_s_begin, observed_s_end] (m along the road; both 0:
  // the whole road). highD's drone sees 420 m of a longer motorway, so traffic enters and leaves
  // its view already under way: lane changes begun upstream, road ahead beyond the view. The
  // highD-like scenarios simulate more road on either side and record only that stretch as
  // highD files (highd_recording.h); the NGSIM-format table and the counters cover the road.
  double observed_s_begin = 0.0;
  double observed_s_end = 0.0;
  // The calibrated population file (in traffic/data) fitted to this scenario's kind of traffic.
  std::string population = "population.json";
};

// Throws InputError naming the field and the scenario on an inconsistent spec (non-positive
// speeds, negative demand, shares outside [0, 1], a bottleneck outside the road, exits without
// an off-ramp, ...). Also checks that the road can be built.
void Validate(const ScenarioSpec& spec);

// The built-in scenario names, in a stable order.
std::vector<std::string> ScenarioNames();

// The built-in scenario of that name. Throws InputError("unknown scenario 'X' (known: a, b, ...)").
ScenarioSpec MakeScenario(const std::string& name);

}  // namespace mpdm
