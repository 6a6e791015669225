#include "mpdm/traffic/scenario.h"

#include <cmath>
#include <sstream>
#include <stdexcept>

#include "mpdm/common/error.h"

namespace mpdm {
namespace {

// NGSIM Direction codes.
constexpr int kEastbound = 1;
constexpr int kSouthbound = 4;

// US-101 (Hollywood Freeway, southbound): 2,100 ft between the Ventura on-ramp and the Cahuenga
// off-ramp. The on-ramp feeds the auxiliary lane, which turns into the off-ramp; the extra lanes
// are listed in id order 6, 7, 8 and, not overlapping, share one slot right of lane 5.
ScenarioSpec Us101Base() {
  ScenarioSpec s;
  s.location = "us-101-sim";
  s.direction = kSouthbound;
  s.road.location = s.location;
  s.road.main_lanes = 5;
  s.road.lane_width = 3.66;
  s.road.length = 640.0;
  s.road.extra_lanes = {{LaneKind::kAuxiliary, 180.0, 500.0},
                        {LaneKind::kOnRamp, 0.0, 180.0},
                        {LaneKind::kOffRamp, 500.0, 640.0}};
  return s;
}

// I-80 (Emeryville, eastbound): 1,650 ft, six main lanes (lane 1 the HOV lane) and the Powell
// Street on-ramp, which ends inside the section.
ScenarioSpec I80Base() {
  ScenarioSpec s;
  s.location = "i-80-sim";
  s.direction = kEastbound;
  s.road.location = s.location;
  s.road.main_lanes = 6;
  s.road.lane_width = 3.66;
  s.road.length = 500.0;
  s.road.extra_lanes = {{LaneKind::kOnRamp, 0.0, 250.0}};
  return s;
}

// highD (German A-roads near Cologne, drone-recorded): one driving direction of three main lanes
// of 3.75 m (the recordings' markings are 3.65-4.08 m apart), straight, no ramps; the drone sees
// 420 m, simulated with 300 m before them (10 s at highD's speeds: a lane change takes about 6 s
// and is decided before it shows) and 150 m after. Trucks (a fifth of the vehicles there) keep
// to the two right lanes.
ScenarioSpec HighDBase() {
  ScenarioSpec s;
  s.location = "highd-sim";
  s.direction = 2;  // highD's drivingDirection 2 (towards +x); NGSIM's code for northbound
  s.road.location = s.location;
  s.road.main_lanes = 3;
  s.road.lane_width = 3.75;
  s.observed_s_begin = 300.0;
  s.observed_s_end = 720.0;
  s.road.length = 870.0;
  s.population = "population_highd.json";
  return s;
}

// The highD demand levels, from the recordings (flow per lane and direction, truck share):
// free as recording 06 (690 veh/h/lane, 27 % trucks), dense as 30 and 36 (950-1,260 veh/h/lane,
// 17-25 % trucks), congested as 26 (1,200-1,700 veh/h/lane at 14-22 m/s, 16 % trucks).
// free_flow_speed is the median free speed of highD's cars fitted by `mpdm calibrate`
// (docs/calibration-highd.md), which the highD population's desired_speed_factor is relative to.
ScenarioSpec WithHighDDemand(ScenarioSpec s, const std::string& level) {
  s.free_flow_speed = 32.1;
  s.motorcycle_share = 0.0;
  if (level == "free") {
    s.mainline_inflow = 700.0;
    s.truck_share = 0.27;
  } else if (level == "dense") {
    s.mainline_inflow = 1150.0;
    s.truck_share = 0.21;
  } else {
    s.mainline_inflow = 1500.0;
    s.truck_share = 0.16;
    // The last 80 m the drone sees, as in the recordings whose queue reaches into the view.
    s.bottleneck = BottleneckSpec{.s_begin = s.observed_s_end - 80.0,
                                  .s_end = s.observed_s_end,
                                  .speed = 15.0,
                                  .wave_amplitude = 6.0,
                                  .wave_period_s = 90.0,
                                  .approach = 150.0};
  }
  return s;
}

// The three demand levels. free_flow_speed is the mean DESIRED speed; IDM drivers cruise below
// it at these densities (the (v/v0)^4 term), so it sits above the target mean speeds: free flow
// about 27 m/s, dense about 19 m/s. Dense demand is close to the capacity the default
// population (1.4 s mean time gap) sustains over 15 minutes: 1,700 veh/h/lane and more break
// down into congestion. Congested demand exceeds the capacity of a slow downstream stretch whose
// cap swings between about 7 and 19 m/s, so a queue with stop-and-go waves fills the section, as
// in NGSIM US-101 7:50-8:35; the excess demand that cannot enter is reported by the generator.
ScenarioSpec WithDemand(ScenarioSpec s, const std::string& level, double ramp_scale) {
  const double length = s.road.length;
  if (level == "free") {
    s.free_flow_speed = 33.0;
    s.mainline_inflow = 1200.0;
    s.onramp_inflow = 600.0 * ramp_scale;
    s.truck_share = 0.03;
  } else if (level == "dense") {
    s.free_flow_speed = 32.0;
    s.mainline_inflow = 1600.0;
    s.onramp_inflow = 600.0 * ramp_scale;
    s.truck_share = 0.04;
  } else {
    s.free_flow_speed = 30.0;
    s.mainline_inflow = 2000.0;
    s.onramp_inflow = 800.0 * ramp_scale;
    s.truck_share = 0.04;
    s.bottleneck = BottleneckSpec{.s_begin = length - 100.0,
                                  .s_end = length,
                                  .speed = 13.0,
                                  .wave_amplitude = 6.0,
                                  .wave_period_s = 70.0,
                                  .approach = 120.0};
  }
  return s;
}

ScenarioSpec Build(const std::string& name) {
  const auto dash = name.find('-');
  const std::string site = name.substr(0, dash);
  const std::string level = name.substr(dash + 1);
  ScenarioSpec s;
  if (site == "us101") {
    s = WithDemand(Us101Base(), level, 1.0);
    s.exit_fraction = level == "free" ? 0.08 : level == "dense" ? 0.10 : 0.12;
  } else if (site == "highd") {
    s = WithHighDDemand(HighDBase(), level);
  } else {
    s = WithDemand(I80Base(), level, 0.9);
    s.exit_fraction = 0.0;
  }
  s.name = name;
  const std::string site_text = site == "us101" ? "US-101-like 5 lanes + ramps, 640 m"
                                : site == "highd"
                                    ? "highD-like 3 lanes, straight, 420 m seen of 870 m"
                                    : "I-80-like 6 lanes + ending on-ramp, 500 m";
  std::ostringstream d;
  d << site_text << ": ";
  if (level == "free") d << "free flow, ";
  if (level == "dense") d << "dense flow, ";
  if (level == "congested") d << "congested (stop-and-go behind a bottleneck), ";
  d << FormatNumber(s.mainline_inflow) << " veh/h/lane at " << FormatNumber(s.free_flow_speed)
    << " m/s";
  s.description = d.str();
  return s;
}

void Check(bool ok, const ScenarioSpec& s, const std::string& field, const std::string& why) {
  if (!ok) throw InputError("scenario '" + s.name + "': " + field + ": " + why);
}

}  // namespace

void Validate(const ScenarioSpec& s) {
  Check(!s.location.empty(), s, "location", "must not be empty");
  Check(s.road.location == s.location, s, "road.location",
        "must equal location '" + s.location + "'");
  Check(std::isfinite(s.free_flow_speed) && s.free_flow_speed > 0, s, "free_flow_speed",
        "must be positive, got " + FormatNumber(s.free_flow_speed));
  Check(std::isfinite(s.mainline_inflow) && s.mainline_inflow >= 0, s, "mainline_inflow",
        "must be >= 0, got " + FormatNumber(s.mainline_inflow));
  Check(std::isfinite(s.onramp_inflow) && s.onramp_inflow >= 0, s, "onramp_inflow",
        "must be >= 0, got " + FormatNumber(s.onramp_inflow));
  Check(s.exit_fraction >= 0 && s.exit_fraction <= 1, s, "exit_fraction",
        "must be in [0, 1], got " + FormatNumber(s.exit_fraction));
  Check(s.truck_share >= 0 && s.motorcycle_share >= 0 && s.truck_share + s.motorcycle_share <= 1, s,
        "truck_share", "truck and motorcycle shares must be >= 0 and sum to at most 1");
  Check(std::isfinite(s.min_headway_s) && s.min_headway_s > 0, s, "min_headway_s",
        "must be positive, got " + FormatNumber(s.min_headway_s));
  // Demand above 1 / min_headway per lane cannot be produced by the arrival process.
  Check(s.mainline_inflow * s.min_headway_s < 3600.0, s, "mainline_inflow",
        "exceeds 3600 / min_headway_s veh/h");
  bool has_onramp = false, has_offramp = false;
  for (const auto& lane : s.road.extra_lanes) {
    has_onramp |= lane.kind == LaneKind::kOnRamp && lane.s_begin == 0.0;
    has_offramp |= lane.kind == LaneKind::kOffRamp;
  }
  Check(s.onramp_inflow == 0 || has_onramp, s, "onramp_inflow",
        "needs an on-ramp lane starting at s = 0");
  Check(s.exit_fraction == 0 || has_offramp, s, "exit_fraction", "needs an off-ramp lane");
  if (s.bottleneck) {
    const BottleneckSpec& b = *s.bottleneck;
    Check(b.s_begin >= 0 && b.s_begin < b.s_end && b.s_end <= s.road.length, s, "bottleneck",
          "[" + FormatNumber(b.s_begin) + ", " + FormatNumber(b.s_end) +
              "] m must lie inside the road");
    Check(std::isfinite(b.speed) && b.speed > 0, s, "bottleneck.speed", "must be positive");
    Check(b.wave_amplitude >= 0 && b.wave_amplitude < b.speed, s, "bottleneck.wave_amplitude",
          "must be in [0, speed)");
    Check(b.wave_period_s > 0 && b.approach >= 0, s, "bottleneck",
          "wave_period_s must be positive and approach >= 0");
  }
  if (s.observed_s_begin != 0 || s.observed_s_end != 0) {
    Check(s.observed_s_begin >= 0 && s.observed_s_begin < s.observed_s_end &&
              s.observed_s_end <= s.road.length,
          s, "observed_s_begin",
          "[" + FormatNumber(s.observed_s_begin) + ", " + FormatNumber(s.observed_s_end) +
              "] m must lie inside the road");
  }
  try {
    (void)Road::FromSpec(s.road);
  } catch (const std::invalid_argument& e) {
    Check(false, s, "road", e.what());
  }
}

std::vector<std::string> ScenarioNames() {
  return {"us101-free",    "us101-dense", "us101-congested", "i80-free",       "i80-dense",
          "i80-congested", "highd-free",  "highd-dense",     "highd-congested"};
}

ScenarioSpec MakeScenario(const std::string& name) {
  const std::vector<std::string> names = ScenarioNames();
  for (const std::string& known : names) {
    if (known == name) return Build(name);
  }
  std::string list;
  for (const std::string& known : names) list += (list.empty() ? "" : ", ") + known;
  throw InputError("unknown scenario '" + name + "' (known: " + list + ")");
}

}  // namespace mpdm
