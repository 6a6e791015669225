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

// Generated highD-like traffic (location "highd-sim") is observed as the shared highD copy was
// recorded: at 5 Hz (the recording's odd frames, highD's file frames on the 10 Hz grid), with
// velocities from the unsmoothed positions around those frames and accelerations as finite
// differences of those velocities, resampled to 10 Hz exactly as highD's reader does (Hermite,
// highd.h). Smoothed at 10 Hz instead, a model trained on it read the real files' interpolation
// as motion (docs/results.md).
constexpr char kObservedAsHighD[] = "highd-sim";
constexpr int kHighDFrameStep = 2;  // 10 Hz frames per highD file frame (5 Hz)

// Positions x, y (m) at consecutive 10 Hz frames, the first at frame `first_frame`, observed at
// highD's rate; one point per input frame (frames outside the first and last observed one are
// extrapolated from the nearest interval). Empty when fewer than three frames are observed.
std::vector<TrackPoint> ObserveAsHighD(std::span<const double> x, std::span<const double> y,
                                       std::int64_t first_frame) {
  const std::size_t n = x.size();
  std::vector<std::size_t> knots;  // observed frames with a neighbour on either side
  for (std::size_t i = 1; i + 1 < n; ++i) {
    if ((first_frame + static_cast<std::int64_t>(i) - 1) % kHighDFrameStep == 0) knots.push_back(i);
  }
  if (knots.size() < 3) return {};
  const double h = kHighDFrameStep * kFrameSeconds;
  std::vector<KnotState> k(knots.size());
  for (std::size_t j = 0; j < knots.size(); ++j) {
    const std::size_t i = knots[j];
    k[j].x = x[i];
    k[j].y = y[i];
    k[j].vx = (x[i + 1] - x[i - 1]) / (2.0 * kFrameSeconds);
    k[j].vy = (y[i + 1] - y[i - 1]) / (2.0 * kFrameSeconds);
  }
  for (std::size_t j = 0; j < k.size(); ++j) {
    const std::size_t a = j == 0 ? 0 : j - 1, b = std::min(j + 1, k.size() - 1);
    const double dt = static_cast<double>(b - a) * h;
    k[j].ax = (k[b].vx - k[a].vx) / dt;
    k[j].ay = (k[b].vy - k[a].vy) / dt;
  }
  std::vector<TrackPoint> points(n);
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t j =
        std::min(i < knots.front() ? 0 : (i - knots.front()) / kHighDFrameStep, knots.size() - 2);
    const double u = (static_cast<double>(i) - static_cast<double>(knots[j])) / kHighDFrameStep;
    const KnotState s = HermiteBetween(k[j], k[j + 1], u, h);
    TrackPoint& p = points[i];
    p.frame = static_cast<std::int32_t>(first_frame + static_cast<std::int64_t>(i));
    p.x = s.x;
    p.y = s.y;
    p.vx = s.vx;
    p.vy = s.vy;
    p.ax = s.ax;
    p.ay = s.ay;
  }
  return points;
}

// Centre positions and their derivatives for one contiguous run of rows: smoothed, or observed
// as highD records (`as_highd`; a run too short to hold three observed frames is smoothed).
Track BuildTrack(const NgsimTable& table, std::span<const std::size_t> rows, int segment,
                 const RecordingOptions& options, bool as_highd) {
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
  if (as_highd) track.points = ObserveAsHighD(x, y, table.rows[rows.front()].frame_id);
  if (track.points.empty()) {
    const SmoothedSignal sx = SmoothSavitzkyGolay(x, kFrameSeconds, options.smoothing_half_window);
    const SmoothedSignal sy = SmoothSavitzkyGolay(y, kFrameSeconds, options.smoothing_half_window);
    track.points.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      TrackPoint& p = track.points[i];
      p.frame = static_cast<std::int32_t>(table.rows[rows[i]].frame_id);
      p.x = sx.value[i];
      p.y = sy.value[i];
      p.vx = sx.rate[i];
      p.vy = sy.rate[i];
      p.ax = sx.rate2[i];
      p.ay = sy.rate2[i];
    }
  }
  double heading = 0.0;
  for (TrackPoint& p : track.points) {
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
    rec.tracks.push_back(BuildTrack(table, std::span(rows).subspan(begin, i - begin), segment,
                                    options, location == kObservedAsHighD));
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
