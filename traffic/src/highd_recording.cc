#include "mpdm/traffic/highd_recording.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <stdexcept>
#include <vector>

#include "mpdm/common/error.h"
#include "mpdm/common/units.h"
#include "mpdm/traffic/traffic_simulation.h"

namespace mpdm {
namespace {

constexpr double kFileFrameRate = 5.0;  // Hz: the shared highD copy's
constexpr int kStep = 2;                // 10 Hz frames per file frame

double ToGrid(double v) { return std::round(v * 100.0) / 100.0; }  // the release's 0.01

// An AR(1) sequence with stationary sd `sd` and lag-1 correlation `rho`, started stationary.
class Ar1 {
 public:
  Ar1(double sd, double rho) : sd_(sd), rho_(rho) {}
  double Next(std::mt19937_64& rng) {
    const double z = gauss_(rng);
    e_ = first_ ? sd_ * z : rho_ * e_ + std::sqrt(1.0 - rho_ * rho_) * sd_ * z;
    first_ = false;
    return e_;
  }

 private:
  double sd_, rho_, e_ = 0;
  bool first_ = true;
  std::normal_distribution<double> gauss_{0.0, 1.0};
};

}  // namespace

bool RecordableAsHighD(const ScenarioSpec& scenario) {
  return scenario.road.curvature == 0.0 && scenario.road.extra_lanes.empty();
}

HighDTable RecordAsHighD(const GeneratedTraffic& traffic, const ScenarioSpec& scenario,
                         const DriverPopulation& population, std::uint64_t seed) {
  const SyntheticRoadSpec& road = scenario.road;
  if (!RecordableAsHighD(scenario)) {
    throw InputError("scenario '" + scenario.name +
                     "': a highD-format recording needs a straight road of main lanes only");
  }
  for (const double rho : {population.velocity_error_longitudinal_correlation,
                           population.velocity_error_lateral_correlation}) {
    if (!(rho >= 0 && rho < 1)) {
      throw std::invalid_argument("RecordAsHighD: a velocity error correlation outside [0, 1)");
    }
  }
  if (!(population.velocity_error_longitudinal_mps >= 0) ||
      !(population.velocity_error_lateral_mps >= 0)) {
    throw std::invalid_argument("RecordAsHighD: a negative or NaN velocity error");
  }
  HighDTable out;
  out.source = traffic.table.source;
  out.meta.id = 1;
  out.meta.frame_rate = kFileFrameRate;
  out.meta.location_id = kGeneratedHighDLocationId;
  for (int k = 0; k <= road.main_lanes; ++k) {
    out.meta.lower_lane_markings.push_back(ToGrid(kMedianMarkingY + k * road.lane_width));
  }

  const bool windowed = scenario.observed_s_begin != 0 || scenario.observed_s_end != 0;
  const double seen_begin = windowed ? scenario.observed_s_begin : 0.0;
  const double seen_end = windowed ? scenario.observed_s_end : road.length;
  std::map<std::int64_t, std::vector<const NgsimRow*>> rows_of;
  for (const NgsimRow& r : traffic.table.rows) rows_of[r.vehicle_id].push_back(&r);
  std::mt19937_64 rng = MakeTrafficRng(scenario.name, seed, 3);
  std::int32_t last_file_frame = 0;
  for (auto& [id, rows] : rows_of) {
    std::sort(rows.begin(), rows.end(),
              [](const NgsimRow* a, const NgsimRow* b) { return a->frame_id < b->frame_id; });
    const double length = rows.front()->length * kFeetToMeters;
    const double width = rows.front()->width * kFeetToMeters;
    const auto centre_s = [&](const NgsimRow* r) {
      return r->local_y * kFeetToMeters - length / 2;
    };
    const auto centre_d = [&](const NgsimRow* r) { return -r->local_x * kFeetToMeters; };
    Ar1 along(population.velocity_error_longitudinal_mps,
              population.velocity_error_longitudinal_correlation);
    Ar1 across(population.velocity_error_lateral_mps,
               population.velocity_error_lateral_correlation);
    std::vector<HighDTrackRow> knots;
    for (std::size_t i = 1; i + 1 < rows.size(); ++i) {
      const NgsimRow* r = rows[i];
      if (r->frame_id % kStep != 1) continue;
      if (rows[i - 1]->frame_id + 1 != r->frame_id || rows[i + 1]->frame_id != r->frame_id + 1) {
        continue;  // the generator's tracks are contiguous; a gap leaves the frame unobserved
      }
      if (centre_s(r) < seen_begin || centre_s(r) > seen_end) continue;  // out of view
      const double vs = (centre_s(rows[i + 1]) - centre_s(rows[i - 1])) / (2 * kFrameSeconds);
      const double vd = (centre_d(rows[i + 1]) - centre_d(rows[i - 1])) / (2 * kFrameSeconds);
      HighDTrackRow k;
      k.frame = static_cast<std::int32_t>((r->frame_id + 1) / kStep);
      k.id = id;
      k.width = ToGrid(length);
      k.height = ToGrid(width);
      // Direction 2: image x is s from where the view begins, image y grows away from the
      // median (d = median - y).
      k.x = ToGrid(centre_s(r) - seen_begin - length / 2);
      k.y = ToGrid(kMedianMarkingY - centre_d(r) - width / 2);
      k.vx = ToGrid(vs + along.Next(rng));
      k.vy = ToGrid(-vd - across.Next(rng));
      k.lane_id = r->lane_id;
      knots.push_back(k);
    }
    if (knots.size() < 3) continue;
    for (std::size_t j = 0; j < knots.size(); ++j) {
      const std::size_t a = j == 0 ? 0 : j - 1, b = std::min(j + 1, knots.size() - 1);
      const double dt = static_cast<double>(knots[b].frame - knots[a].frame) / kFileFrameRate;
      knots[j].ax = ToGrid((knots[b].vx - knots[a].vx) / dt);
      knots[j].ay = ToGrid((knots[b].vy - knots[a].vy) / dt);
    }
    HighDTrackMeta m;
    m.id = id;
    m.width = knots.front().width;
    m.height = knots.front().height;
    m.initial_frame = knots.front().frame;
    m.final_frame = knots.back().frame;
    m.num_frames = static_cast<std::int32_t>(knots.size());
    m.truck = rows.front()->vehicle_class == 3;
    m.driving_direction = 2;
    for (std::size_t j = 1; j < knots.size(); ++j) {
      m.num_lane_changes += knots[j].lane_id != knots[j - 1].lane_id;
    }
    out.tracks_meta.push_back(m);
    ++out.meta.num_vehicles;
    ++(m.truck ? out.meta.num_trucks : out.meta.num_cars);
    last_file_frame = std::max(last_file_frame, m.final_frame);
    out.rows.insert(out.rows.end(), knots.begin(), knots.end());
  }
  out.meta.duration = ToGrid(last_file_frame / kFileFrameRate);
  return out;
}

}  // namespace mpdm
