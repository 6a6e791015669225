#include "mpdm/traffic/generator.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "mpdm/common/error.h"
#include "mpdm/common/units.h"
#include "mpdm/traffic/traffic_simulation.h"

namespace mpdm {

namespace {

constexpr double kDt = kFrameSeconds;
constexpr double kNoTimeHeadway = 9999.99;  // NGSIM's value for "no headway"
constexpr double kStoppedFtPerS = 0.1;
// Global frame: a state-plane-like origin (ft) and the direction of travel, -30 degrees.
constexpr double kGlobalOriginX = 6451000.0;
constexpr double kGlobalOriginY = 1873000.0;
constexpr double kGlobalHeading = -std::numbers::pi / 6.0;

double Round3(double v) { return std::nearbyint(v * 1000.0) / 1000.0; }

void CheckOptions(const GeneratorOptions& o) {
  CheckArgument(std::isfinite(o.minutes) && o.minutes > 0, "minutes", "must be positive");
  CheckArgument(std::isfinite(o.warmup_s) && o.warmup_s >= 0, "warmup_s", "must be >= 0");
  CheckArgument(o.collision_check_interval >= 1, "collision_check_interval", "must be >= 1");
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
  TrafficSimulation traffic(spec, options.seed, options.population,
                            options.collision_check_interval);
  std::mt19937_64 noise_rng = MakeTrafficRng(spec.name, options.seed, 2);
  const Road& road = traffic.road();

  GeneratedTraffic out;
  out.scenario = spec.name;
  out.table.source = "generated " + spec.name + " seed " + std::to_string(options.seed);
  out.table.locations = {spec.location};
  out.table.present.fill(true);

  const long warmup_steps = std::lround(options.warmup_s / kDt);
  const long record_steps = std::max(1L, std::lround(options.minutes * 60.0 / kDt));
  const long total_steps = warmup_steps + record_steps;
  const double total_s = total_steps * kDt;
  out.table.rows.reserve(static_cast<std::size_t>(record_steps) * 64);

  std::vector<std::vector<std::pair<double, int>>> by_lane(
      static_cast<std::size_t>(road.lanes().back().id) + 1);
  std::vector<double> local_y(0);
  std::normal_distribution<double> gauss(0.0, 1.0);
  const double noise_x_ft = options.population.noise_lateral_m * kMetersToFeet;
  const double noise_y_ft = options.population.noise_longitudinal_m * kMetersToFeet;
  double speed_sum = 0;
  std::vector<std::int32_t> frames;  // by vehicle id

  for (long step = 1; step <= total_steps; ++step) {
    const bool recording = step > warmup_steps;
    traffic.Step(recording ? out.recorded : out.warmup);
    if (recording) {
      const std::int64_t frame = step - warmup_steps;
      const World& w = traffic.world();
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
        r.vehicle_class = static_cast<std::int32_t>(traffic.vehicle_class(v.id));
        r.velocity = Round3(v.state.speed * kMetersToFeet);
        r.acceleration = Round3(v.state.accel * kMetersToFeet);
        r.lane_id = v.pose.lane_id;
        r.time_headway = kNoTimeHeadway;
        r.direction = spec.direction;
        r.location = 0;
        out.table.rows.push_back(r);
        if (frames.size() <= static_cast<std::size_t>(v.id)) {
          frames.resize(static_cast<std::size_t>(v.id) + 1, 0);
        }
        ++frames[static_cast<std::size_t>(v.id)];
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

  out.never_entered = traffic.queued();
  // Total_Frames, and the count of distinct vehicles.
  for (NgsimRow& r : out.table.rows) {
    r.total_frames = frames[static_cast<std::size_t>(r.vehicle_id)];
  }
  out.recorded_vehicles = std::count_if(frames.begin(), frames.end(), [](int n) { return n > 0; });
  out.simulated_s = total_s;
  out.recorded_s = record_steps * kDt;
  out.mean_speed_mps =
      out.table.rows.empty() ? 0.0 : speed_sum / static_cast<double>(out.table.rows.size());
  out.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  return out;
}

}  // namespace mpdm
