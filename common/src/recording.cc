#include "mpdm/common/recording.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <numeric>

#include "mpdm/common/error.h"
#include "mpdm/common/highd.h"
#include "mpdm/common/lane_estimation.h"
#include "mpdm/common/smoothing.h"
#include "mpdm/common/units.h"
#include "text_input.h"

namespace mpdm {
namespace {

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// NGSIM files are named after their site ("trajectories-0750am-0805am" lives in a us-101 folder,
// the shared pieces are named "us101_...", "I-80_..."): the name is all a headerless file offers.
std::string GuessLocation(const std::string& source) {
  const std::string name = Lower(source.substr(source.find_last_of('/') + 1));
  if (name.find("us101") != std::string::npos || name.find("us-101") != std::string::npos ||
      name.find("us_101") != std::string::npos) {
    return "us-101";
  }
  if (name.find("i80") != std::string::npos || name.find("i-80") != std::string::npos ||
      name.find("i_80") != std::string::npos) {
    return "i-80";
  }
  if (name.find("lankershim") != std::string::npos) return "lankershim";
  if (name.find("peachtree") != std::string::npos) return "peachtree";
  return "unknown";
}

// Smoothed centre positions and their derivatives for one contiguous run of rows.
Track BuildTrack(const NgsimTable& table, std::span<const std::size_t> rows, int segment,
                 const RecordingOptions& options) {
  const NgsimRow& first = table.rows[rows.front()];
  Track track;
  track.vehicle_id = first.vehicle_id;
  track.segment = segment;
  track.length = table.Has(NgsimColumn::kLength) && first.length > 0 ? first.length * kFeetToMeters
                                                                     : options.default_length_m;
  track.width = table.Has(NgsimColumn::kWidth) && first.width > 0 ? first.width * kFeetToMeters
                                                                  : options.default_width_m;
  track.vehicle_class = table.Has(NgsimColumn::kClass) ? first.vehicle_class : 2;

  const std::size_t n = rows.size();
  std::vector<double> x(n), y(n);
  for (std::size_t i = 0; i < n; ++i) {
    const NgsimRow& r = table.rows[rows[i]];
    x[i] = r.local_y * kFeetToMeters - 0.5 * track.length;  // front centre -> centre
    y[i] = -r.local_x * kFeetToMeters;
  }
  const SmoothedSignal sx = SmoothSavitzkyGolay(x, kFrameSeconds, options.smoothing_half_window);
  const SmoothedSignal sy = SmoothSavitzkyGolay(y, kFrameSeconds, options.smoothing_half_window);
  track.points.resize(n);
  double heading = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    TrackPoint& p = track.points[i];
    p.frame = static_cast<std::int32_t>(table.rows[rows[i]].frame_id);
    p.x = sx.value[i];
    p.y = sy.value[i];
    p.vx = sx.rate[i];
    p.vy = sy.rate[i];
    p.ax = sx.rate2[i];
    p.ay = sy.rate2[i];
    // Below walking pace the direction of a differentiated noisy position is meaningless.
    if (std::hypot(p.vx, p.vy) > 0.5) heading = std::atan2(p.vy, p.vx);
    p.heading = heading;
  }
  return track;
}

Recording BuildOne(const NgsimTable& table, std::vector<std::size_t> rows,
                   const std::string& location, const RecordingOptions& options) {
  Recording rec;
  rec.source = table.source;
  rec.location = location;
  rec.rows = rows.size();
  rec.lane_ids_from_file = table.Has(NgsimColumn::kLaneId);
  std::sort(rows.begin(), rows.end(), [&](std::size_t a, std::size_t b) {
    const NgsimRow& ra = table.rows[a];
    const NgsimRow& rb = table.rows[b];
    return ra.vehicle_id != rb.vehicle_id ? ra.vehicle_id < rb.vehicle_id
                                          : ra.frame_id < rb.frame_id;
  });
  // Split where the vehicle changes or frames jump.
  std::size_t begin = 0;
  int segment = 0;
  for (std::size_t i = 1; i <= rows.size(); ++i) {
    const bool cut = i == rows.size() ||
                     table.rows[rows[i]].vehicle_id != table.rows[rows[i - 1]].vehicle_id ||
                     table.rows[rows[i]].frame_id != table.rows[rows[i - 1]].frame_id + 1;
    if (!cut) continue;
    rec.tracks.push_back(
        BuildTrack(table, std::span(rows).subspan(begin, i - begin), segment, options));
    const bool same_vehicle =
        i < rows.size() && table.rows[rows[i]].vehicle_id == table.rows[rows[i - 1]].vehicle_id;
    segment = same_vehicle ? segment + 1 : 0;
    begin = i;
  }

  std::vector<LaneSample> samples;
  samples.reserve(rows.size());
  std::size_t k = 0;
  for (const Track& t : rec.tracks) {
    for (const TrackPoint& p : t.points) {
      samples.push_back({p.x, p.y, p.vy, rec.lane_ids_from_file ? table.rows[rows[k]].lane_id : 0});
      ++k;
    }
  }
  LaneEstimationOptions lane_options;
  lane_options.bin_m = options.lane_bin_m;
  rec.road = EstimateRoad(location, samples, lane_options);

  rec.first_frame = rec.tracks.front().first_frame();
  rec.last_frame = rec.tracks.front().last_frame();
  for (Track& t : rec.tracks) {
    rec.first_frame = std::min(rec.first_frame, t.first_frame());
    rec.last_frame = std::max(rec.last_frame, t.last_frame());
    for (TrackPoint& p : t.points) p.lane_id = rec.road.LaneAt(p.x, p.y).value_or(0);
  }
  return rec;
}

}  // namespace

const TrackPoint* Track::At(std::int32_t frame) const {
  if (points.empty() || frame < first_frame() || frame > last_frame()) return nullptr;
  return &points[static_cast<std::size_t>(frame - first_frame())];
}

double Recording::duration_s() const {
  return tracks.empty() ? 0.0 : (last_frame - first_frame) * kFrameSeconds;
}

std::size_t Recording::FrameCount() const {
  if (tracks.empty()) return 0;
  std::vector<bool> seen(static_cast<std::size_t>(last_frame - first_frame + 1), false);
  for (const Track& t : tracks) {
    std::fill(seen.begin() + (t.first_frame() - first_frame),
              seen.begin() + (t.last_frame() - first_frame + 1), true);
  }
  return static_cast<std::size_t>(std::count(seen.begin(), seen.end(), true));
}

std::vector<Recording> BuildRecordings(const NgsimTable& table, const RecordingOptions& options) {
  MPDM_CHECK_ARGUMENT(options.smoothing_half_window >= 1, "smoothing_half_window", "must be >= 1");
  MPDM_CHECK_ARGUMENT(options.min_lane_hold_frames >= 1, "min_lane_hold_frames", "must be >= 1");
  if (table.rows.empty()) throw InputError(table.source + ": no trajectory rows");
  const std::size_t locations = std::max<std::size_t>(1, table.locations.size());
  std::vector<std::vector<std::size_t>> by_location(locations);
  for (std::size_t i = 0; i < table.rows.size(); ++i) {
    const auto loc = static_cast<std::size_t>(table.rows[i].location);
    by_location[loc < locations ? loc : 0].push_back(i);
  }
  std::vector<Recording> out;
  for (std::size_t loc = 0; loc < locations; ++loc) {
    if (by_location[loc].empty()) continue;
    std::string name = loc < table.locations.size() ? Lower(table.locations[loc]) : "";
    if (name.empty()) name = GuessLocation(table.source);
    out.push_back(BuildOne(table, std::move(by_location[loc]), name, options));
  }
  return out;
}

const char* ToString(RecordingFormat format) {
  return format == RecordingFormat::kHighD ? "highD" : "NGSIM";
}

std::vector<Recording> LoadRecordings(const std::string& path, const RecordingOptions& options) {
  if (IsHighDTracksHeader(ReadFirstLine(path))) return BuildHighDRecordings(ReadHighD(path));
  return BuildRecordings(ReadNgsimFile(path), options);
}

std::optional<std::size_t> FindRecordingOfVehicle(const std::vector<Recording>& recordings,
                                                  std::int64_t id) {
  for (std::size_t i = 0; i < recordings.size(); ++i) {
    for (const Track& t : recordings[i].tracks) {
      if (t.vehicle_id == id) return i;
    }
  }
  return std::nullopt;
}

std::vector<LaneCrossing> FindLaneCrossings(const Recording& recording, bool main_only,
                                            const RecordingOptions& options) {
  MPDM_CHECK_ARGUMENT(options.min_lane_hold_frames >= 1, "min_lane_hold_frames", "must be >= 1");
  MPDM_CHECK_ARGUMENT(options.lane_entry_margin_m >= 0, "lane_entry_margin_m", "must be >= 0");
  const Road& road = recording.road;
  const int hold = options.min_lane_hold_frames;
  std::vector<LaneCrossing> out;
  std::vector<int> held;  // lane with hysteresis, per point
  for (std::size_t ti = 0; ti < recording.tracks.size(); ++ti) {
    const auto& pts = recording.tracks[ti].points;
    held.assign(pts.size(), 0);
    int cur = 0;
    for (std::size_t k = 0; k < pts.size(); ++k) {
      const int raw = pts[k].lane_id;
      if (cur == 0 || raw == 0 || !road.HasLane(cur)) {
        cur = raw;
      } else if (raw != cur) {
        // Margin past the line between `cur` and its neighbour towards `raw`.
        const double s = pts[k].x;
        const bool right = raw > cur;
        const std::optional<int> next = right ? road.RightOf(cur, s) : road.LeftOf(cur, s);
        if (!next) {
          cur = raw;
        } else {
          const double line =
              right ? road.DividingOffset(cur, *next, s) : road.DividingOffset(*next, cur, s);
          const double past = right ? line - pts[k].y : pts[k].y - line;
          if (past >= options.lane_entry_margin_m) cur = raw;
        }
      }
      held[k] = cur;
    }
    // Runs of constant held lane; a run of `hold` frames is stable. A change links two
    // consecutive stable runs; a move over two lanes gives one crossing per dividing line.
    int stable_lane = 0;
    std::size_t stable_start = 0;  // first point of the last stable run
    for (std::size_t i = 0; i < pts.size();) {
      std::size_t j = i;
      while (j < pts.size() && held[j] == held[i]) ++j;
      const int lane = held[i];
      if (lane != 0 && static_cast<int>(j - i) >= hold) {
        if (stable_lane != 0 && lane != stable_lane) {
          const int step = lane > stable_lane ? 1 : -1;
          for (int from = stable_lane; from != lane; from += step) {
            const int to = from + step;
            // The centre's last passage into `to` before the held lane switched at i (the
            // hysteresis lets the held lane lag the centre by the entry margin).
            std::size_t at = i;
            for (std::size_t k = i; k > stable_start; --k) {
              if (pts[k].lane_id == to && pts[k - 1].lane_id != to) {
                at = k;
                break;
              }
            }
            if (!main_only || (road.IsMain(from) && road.IsMain(to))) {
              out.push_back({ti, pts[at].frame, from, to});
            }
          }
        }
        stable_lane = lane;
        stable_start = i;
      }
      i = j;
    }
  }
  return out;
}

}  // namespace mpdm
