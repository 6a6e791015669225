#include "mpdm/calibration/validation.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <map>
#include <numbers>
#include <sstream>
#include <tuple>

#include "mpdm/calibration/recorded_traffic.h"
#include "mpdm/common/error.h"
#include "mpdm/common/units.h"

namespace mpdm {
namespace {

std::vector<double> SortedFinite(std::span<const double> x) {
  std::vector<double> v;
  v.reserve(x.size());
  for (double e : x) {
    if (std::isfinite(e)) v.push_back(e);
  }
  std::sort(v.begin(), v.end());
  return v;
}

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// (location index, vehicle, frame) of a table row.
using RowKey = std::tuple<std::int32_t, std::int64_t, std::int64_t>;

// Bumper positions of a track at a frame.
struct Bumpers {
  double front = 0, rear = 0;
};

Bumpers BumpersAt(const Track& t, const TrackPoint& p) {
  return {p.x + 0.5 * t.length, p.x - 0.5 * t.length};
}

// The crossings between main lanes of a recording, counted into `out` with the duration and
// lateral speed of each accepted logistic fit.
std::vector<LaneCrossing> AddLaneChanges(const Recording& rec,
                                         const GeneratedSampleOptions& options,
                                         TrafficSamples& out) {
  std::vector<LaneCrossing> crossings =
      FindLaneCrossings(rec, /*main_only=*/true, options.recording);
  out.lane_changes += crossings.size();
  for (const LaneChangeObservation& o : AnalyseLaneChanges(rec, crossings, options.lane_change)) {
    if (!o.accepted) continue;
    out.lane_change_duration_s.push_back(o.fit.DurationS());
    out.lateral_speed_at_crossing_mps.push_back(o.lateral_speed_at_crossing_mps);
  }
  return crossings;
}

}  // namespace

double KolmogorovTail(double lambda) {
  if (!(lambda > 0)) return 1.0;
  if (lambda < 1.18) {
    // The Jacobi-theta form converges fast for small lambda, where the alternating series
    // does not: 1 - Q = sqrt(2 pi) / lambda sum_k exp(-(2k - 1)^2 pi^2 / (8 lambda^2)).
    const double y = std::exp(-std::numbers::pi * std::numbers::pi / (8 * lambda * lambda));
    const double y8 = std::pow(y, 8);
    const double cdf = std::sqrt(2 * std::numbers::pi) / lambda *
                       (y + std::pow(y, 9) + std::pow(y, 25) + std::pow(y8, 6) * y);
    return std::clamp(1.0 - cdf, 0.0, 1.0);
  }
  double sum = 0, sign = 1;
  for (int k = 1; k <= 100; ++k) {
    const double term = sign * std::exp(-2.0 * k * k * lambda * lambda);
    sum += term;
    if (std::fabs(term) < 1e-16) break;
    sign = -sign;
  }
  return std::clamp(2.0 * sum, 0.0, 1.0);
}

KsResult KolmogorovSmirnov(std::span<const double> a, std::span<const double> b) {
  const std::vector<double> x = SortedFinite(a);
  const std::vector<double> y = SortedFinite(b);
  KsResult r;
  r.n_a = x.size();
  r.n_b = y.size();
  if (x.empty() || y.empty()) return r;
  const double na = static_cast<double>(x.size());
  const double nb = static_cast<double>(y.size());
  std::size_t i = 0, j = 0;
  while (i < x.size() && j < y.size()) {
    // Step past every copy of the smaller value on both sides so ties count once.
    const double v = std::min(x[i], y[j]);
    while (i < x.size() && x[i] == v) ++i;
    while (j < y.size() && y[j] == v) ++j;
    r.d = std::max(r.d, std::fabs(static_cast<double>(i) / na - static_cast<double>(j) / nb));
  }
  const double ne = na * nb / (na + nb);
  const double sq = std::sqrt(ne);
  r.p_value = KolmogorovTail((sq + 0.12 + 0.11 / sq) * r.d);
  return r;
}

Histogram CompareHistogram(std::span<const double> a, std::span<const double> b, int bins) {
  CheckArgument(bins >= 1, "bins", "must be at least 1");
  const std::vector<double> x = SortedFinite(a);
  const std::vector<double> y = SortedFinite(b);
  std::vector<double> pooled = x;
  pooled.insert(pooled.end(), y.begin(), y.end());
  std::sort(pooled.begin(), pooled.end());
  Histogram h;
  double lo = SortedQuantile(pooled, 0.01);
  double hi = SortedQuantile(pooled, 0.99);
  if (!(hi > lo)) hi = lo + 1.0;
  for (int k = 0; k <= bins; ++k) h.edges.push_back(lo + (hi - lo) * k / bins);
  const auto fill = [&](const std::vector<double>& v) {
    std::vector<double> f(static_cast<std::size_t>(bins), 0.0);
    for (double e : v) {
      const int k =
          std::clamp(static_cast<int>(std::floor((e - lo) / (hi - lo) * bins)), 0, bins - 1);
      f[static_cast<std::size_t>(k)] += 1.0;
    }
    if (!v.empty()) {
      for (double& c : f) c /= static_cast<double>(v.size());
    }
    return f;
  };
  h.fraction_a = fill(x);
  h.fraction_b = fill(y);
  return h;
}

TrafficSamples TrafficSamplesFromTable(const NgsimTable& table,
                                       const GeneratedSampleOptions& options) {
  TrafficSamples out;
  out.description = table.source;
  const bool has_speed = table.Has(NgsimColumn::kVelocity);

  std::map<RowKey, std::size_t> row_of;
  for (std::size_t i = 0; i < table.rows.size(); ++i) {
    const NgsimRow& r = table.rows[i];
    row_of.emplace(RowKey{r.location, r.vehicle_id, r.frame_id}, i);
  }

  // Speeds and time headways from the table itself.
  for (const NgsimRow& r : table.rows) {
    if (has_speed) out.speed_mps.push_back(r.velocity * kFeetToMeters);
    if (table.Has(NgsimColumn::kTimeHeadway)) {
      if (r.time_headway > 0 && r.time_headway < 9999) out.time_headway_s.push_back(r.time_headway);
    } else if (table.Has(NgsimColumn::kSpaceHeadway) && has_speed) {
      if (r.space_headway > 0 && r.velocity > 0) {
        out.time_headway_s.push_back(r.space_headway / r.velocity);
      }
    } else if (table.Has(NgsimColumn::kPreceding) && has_speed && r.preceding != 0 &&
               r.velocity > 0) {
      const auto it = row_of.find({r.location, r.preceding, r.frame_id});
      if (it != row_of.end()) {
        out.time_headway_s.push_back((table.rows[it->second].local_y - r.local_y) / r.velocity);
      }
    }
  }

  const bool neighbours_from_table = table.Has(NgsimColumn::kPreceding) &&
                                     table.Has(NgsimColumn::kFollowing) &&
                                     table.Has(NgsimColumn::kLaneId);
  const auto settle = static_cast<std::int32_t>(std::lround(3.0 / kFrameSeconds));

  for (const Recording& rec : BuildRecordings(table, options.recording)) {
    std::int32_t location = 0;
    for (std::size_t i = 0; i < table.locations.size(); ++i) {
      if (Lower(table.locations[i]) == rec.location) location = static_cast<std::int32_t>(i);
    }
    std::map<std::int64_t, std::vector<std::size_t>> tracks_of;
    for (std::size_t i = 0; i < rec.tracks.size(); ++i) {
      const Track& t = rec.tracks[i];
      tracks_of[t.vehicle_id].push_back(i);
      out.vehicle_km += std::fabs(t.points.back().x - t.points.front().x) / 1000.0;
      if (!has_speed) {
        for (const TrackPoint& p : t.points) out.speed_mps.push_back(p.vx);
      }
    }
    const auto point_of = [&](std::int64_t vehicle, std::int32_t frame,
                              const Track** track) -> const TrackPoint* {
      const auto it = tracks_of.find(vehicle);
      if (it == tracks_of.end()) return nullptr;
      for (std::size_t ti : it->second) {
        if (const TrackPoint* p = rec.tracks[ti].At(frame)) {
          *track = &rec.tracks[ti];
          return p;
        }
      }
      return nullptr;
    };

    const std::vector<LaneCrossing> crossings = AddLaneChanges(rec, options, out);

    for (const LaneCrossing& c : crossings) {
      const Track& ego = rec.tracks[c.track];
      const std::int32_t start =
          ActionStart(rec, c, options.action_lateral_speed_mps, options.max_action_lookback_s);
      const TrackPoint* ego_p = ego.At(start);

      const Track* lead_track = nullptr;
      const Track* lag_track = nullptr;
      const TrackPoint* lead_p = nullptr;
      const TrackPoint* lag_p = nullptr;
      if (neighbours_from_table) {
        // The vehicle's own leader and follower once it is in the target lane.
        for (std::int32_t f = c.frame; f <= std::min(ego.last_frame(), c.frame + settle); ++f) {
          const auto it = row_of.find({location, ego.vehicle_id, f});
          if (it == row_of.end() || table.rows[it->second].lane_id != c.to_lane) continue;
          const NgsimRow& r = table.rows[it->second];
          if (r.preceding != 0) lead_p = point_of(r.preceding, start, &lead_track);
          if (r.following != 0) lag_p = point_of(r.following, start, &lag_track);
          break;
        }
      } else {
        double best_ahead = 1e300, best_behind = 1e300;
        for (const Track& t : rec.tracks) {
          if (&t == &ego) continue;
          const TrackPoint* p = t.At(start);
          if (p == nullptr || p->lane_id != c.to_lane) continue;
          const double d = p->x - ego_p->x;
          if (d >= 0 && d < best_ahead) {
            best_ahead = d;
            lead_p = p;
            lead_track = &t;
          } else if (d < 0 && -d < best_behind) {
            best_behind = -d;
            lag_p = p;
            lag_track = &t;
          }
        }
      }
      if (lead_p == nullptr || lag_p == nullptr) continue;
      const Bumpers e = BumpersAt(ego, *ego_p);
      out.accepted_lead_gap_m.push_back(BumpersAt(*lead_track, *lead_p).rear - e.front);
      out.accepted_lag_gap_m.push_back(e.rear - BumpersAt(*lag_track, *lag_p).front);
    }
  }
  return out;
}

TrafficSamples TrafficSamplesFromRecordings(std::span<const Recording> recordings,
                                            const GeneratedSampleOptions& options) {
  TrafficSamples out;
  for (const Recording& rec : recordings) {
    if (!out.description.empty()) out.description += ", ";
    out.description += rec.source;
    const TrafficIndex index(rec);
    const std::vector<LaneCrossing> all_crossings = FindLaneCrossings(rec, /*main_only=*/false);
    const auto crossing_frames = CrossingFramesByTrack(rec, all_crossings);
    constexpr std::int32_t kKeeperMargin = 50;  // 5 s
    for (std::size_t ti = 0; ti < rec.tracks.size(); ++ti) {
      const Track& t = rec.tracks[ti];
      out.vehicle_km += std::fabs(t.points.back().x - t.points.front().x) / 1000.0;
      for (const TrackPoint& p : t.points) {
        out.speed_mps.push_back(p.vx);
        if (rec.road.IsMain(p.lane_id)) {
          out.lane.push_back(p.lane_id);
          if (!NearCrossing(crossing_frames[ti], p.frame, kKeeperMargin) && p.frame % 5 == 0) {
            out.keeper_offset_m.push_back(p.y - rec.road.lane(p.lane_id).centre_offset(p.x));
            out.keeper_lateral_speed_mps.push_back(p.vy);
          }
        }
        if (p.vx <= 1.0 || p.lane_id == 0) continue;
        if (const auto lead = index.Ahead(p.frame, p.lane_id, p.x, ti)) {
          const double gap = index.BumperGap({ti, &p}, *lead);
          if (gap > 0) out.time_headway_s.push_back(gap / p.vx);
        }
      }
    }
    const std::vector<LaneCrossing> crossings = AddLaneChanges(rec, options, out);
    GapObservationOptions gap_options;
    gap_options.lateral_speed_mps = options.action_lateral_speed_mps;
    gap_options.max_lookback_s = options.max_action_lookback_s;
    for (const GapObservation& g : GapObservations(index, crossings, gap_options)) {
      if (!std::isfinite(g.accepted.lead_m) || !std::isfinite(g.accepted.lag_m)) continue;
      out.accepted_lead_gap_m.push_back(g.accepted.lead_m);
      out.accepted_lag_gap_m.push_back(g.accepted.lag_m);
    }
  }
  return out;
}

std::span<const SampleStatistic> SampleStatistics() {
  static constexpr SampleStatistic kStatistics[] = {
      {"speed", "speed", "m/s", &TrafficSamples::speed_mps, false},
      {"time headway", "time headway", "s", &TrafficSamples::time_headway_s, false},
      {"lane-change duration (5-95 %)", "lane-change duration", "s",
       &TrafficSamples::lane_change_duration_s, false},
      {"lateral speed at the crossing", "lateral speed at crossing", "m/s",
       &TrafficSamples::lateral_speed_at_crossing_mps, false},
      {"accepted lead gap", "lead gap", "m", &TrafficSamples::accepted_lead_gap_m, false},
      {"accepted lag gap", "lag gap", "m", &TrafficSamples::accepted_lag_gap_m, false},
      {"lane (1 = next to the median)", "lane", "", &TrafficSamples::lane, true},
      {"lane keepers' offset from the lane centre", "keepers' offset", "m",
       &TrafficSamples::keeper_offset_m, true},
      {"lane keepers' lateral speed", "keepers' lateral speed", "m/s",
       &TrafficSamples::keeper_lateral_speed_mps, true},
  };
  return kStatistics;
}

bool Compared(const SampleStatistic& stat, const TrafficSamples& a, const TrafficSamples& b) {
  return !stat.full_traffic || (!a.lane.empty() && !b.lane.empty());
}

ValidationResult Validate(const TrafficSamples& real, const TrafficSamples& generated) {
  ValidationResult v;
  v.real_description = real.description;
  v.generated_description = generated.description;
  for (const SampleStatistic& stat : SampleStatistics()) {
    if (!Compared(stat, real, generated)) continue;
    const std::vector<double>& a = real.*stat.values;
    const std::vector<double>& b = generated.*stat.values;
    ComparedStatistic s;
    s.name = stat.name;
    s.unit = stat.unit;
    s.real = Summarise(a);
    s.generated = Summarise(b);
    s.ks = KolmogorovSmirnov(a, b);
    s.histogram = CompareHistogram(a, b, 10);
    v.statistics.push_back(std::move(s));
  }
  v.real_lane_changes = real.lane_changes;
  v.generated_lane_changes = generated.lane_changes;
  v.real_vehicle_km = real.vehicle_km;
  v.generated_vehicle_km = generated.vehicle_km;
  v.real_lane_changes_per_vehicle_km = real.LaneChangesPerVehicleKm();
  v.generated_lane_changes_per_vehicle_km = generated.LaneChangesPerVehicleKm();
  return v;
}

}  // namespace mpdm
