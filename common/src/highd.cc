// highD reader: three header CSVs parsed by column name with std::from_chars, then one pass per
// driving direction that maps image axes to the road frame and resamples to 10 Hz.

#include "mpdm/common/highd.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <numeric>
#include <optional>
#include <span>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "mpdm/common/error.h"
#include "mpdm/common/units.h"
#include "text_input.h"

namespace mpdm {
namespace {

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

// Splits at commas; fields trimmed.
void SplitFields(std::string_view line, std::vector<std::string_view>& out) {
  out.clear();
  std::size_t start = 0;
  for (;;) {
    const std::size_t comma = line.find(',', start);
    if (comma == std::string_view::npos) {
      out.push_back(Trim(line.substr(start)));
      return;
    }
    out.push_back(Trim(line.substr(start, comma - start)));
    start = comma + 1;
  }
}

bool IsBlank(std::string_view line) { return Trim(line).empty(); }

// A header CSV read line by line, fields looked up by column name.
class CsvReader {
 public:
  CsvReader(std::string_view text, std::string_view source) : cursor_(text), source_(source) {
    std::string_view line;
    while (cursor_.Next(&line)) {
      if (IsBlank(line)) continue;
      // A UTF-8 byte order mark, as spreadsheet exports write it.
      if (line.starts_with("\xEF\xBB\xBF")) line.remove_prefix(3);
      SplitFields(line, header_);
      header_line_ = cursor_.line_number();
      return;
    }
    throw FileError(source_, 0, "empty file (no header)");
  }

  int Column(std::string_view name) const {
    for (std::size_t i = 0; i < header_.size(); ++i) {
      if (EqualsIgnoreCase(header_[i], name)) return static_cast<int>(i);
    }
    return -1;
  }
  int Require(std::string_view name) const {
    const int c = Column(name);
    if (c < 0) throw FileError(source_, header_line_, "no column '" + std::string(name) + "'");
    return c;
  }

  // The next non-blank line; false at the end. Throws on a line whose field count is not the
  // header's.
  bool Next() {
    std::string_view line;
    while (cursor_.Next(&line)) {
      if (IsBlank(line)) continue;
      SplitFields(line, fields_);
      if (fields_.size() != header_.size()) {
        Fail(std::to_string(fields_.size()) + " fields, the header has " +
             std::to_string(header_.size()));
      }
      return true;
    }
    return false;
  }

  std::size_t line() const { return cursor_.line_number(); }
  std::string_view Field(int c) const { return fields_[static_cast<std::size_t>(c)]; }

  double Double(int c) const {
    const std::string_view f = Field(c);
    double v = 0;
    const auto [end, ec] = std::from_chars(f.data(), f.data() + f.size(), v);
    if (f.empty() || ec != std::errc() || end != f.data() + f.size()) {
      FailColumn(c, "not a number: " + Quoted(f));
    }
    if (!std::isfinite(v)) FailColumn(c, "not finite: " + Quoted(f));
    return v;
  }
  std::int64_t Int(int c) const {
    const std::string_view f = Field(c);
    std::int64_t v = 0;
    const auto [end, ec] = std::from_chars(f.data(), f.data() + f.size(), v);
    if (f.empty() || ec != std::errc() || end != f.data() + f.size()) {
      FailColumn(c, "not an integer: " + Quoted(f));
    }
    return v;
  }
  std::int32_t Int32(int c, std::int64_t lo, std::int64_t hi) const {
    const std::int64_t v = Int(c);
    if (v < lo || v > hi) {
      FailColumn(c, std::to_string(v) + " is outside [" + std::to_string(lo) + ", " +
                        std::to_string(hi) + "]");
    }
    return static_cast<std::int32_t>(v);
  }
  // Sanity ranges keep hostile files from making huge roads or resampled tracks.
  double Bounded(int c, double lo, double hi) const {
    const double v = Double(c);
    if (v < lo || v > hi) {
      FailColumn(
          c, FormatNumber(v) + " is outside [" + FormatNumber(lo) + ", " + FormatNumber(hi) + "]");
    }
    return v;
  }
  double Positive(int c) const {
    const double v = Double(c);
    if (!(v > 0)) FailColumn(c, "must be positive, got " + FormatNumber(v));
    return v;
  }
  // A bounding box side: positive and at most `max` metres.
  double Size(int c, double max) const {
    const double v = Positive(c);
    if (v > max) FailColumn(c, FormatNumber(v) + " m is not a vehicle");
    return v;
  }

  [[noreturn]] void Fail(const std::string& reason) const {
    throw FileError(source_, line(), reason);
  }
  [[noreturn]] void FailColumn(int c, const std::string& reason) const {
    Fail("column " + std::string(header_[static_cast<std::size_t>(c)]) + ": " + reason);
  }

 private:
  LineCursor cursor_;
  std::string source_;
  std::vector<std::string_view> header_;
  std::size_t header_line_ = 0;
  std::vector<std::string_view> fields_;
};

// "8.51;12.59;16.43" -> strictly increasing markings; empty is allowed (no lanes that way).
std::vector<double> ParseMarkings(const CsvReader& csv, int c) {
  std::vector<double> out;
  std::string_view f = csv.Field(c);
  while (!f.empty()) {
    const std::size_t semi = f.find(';');
    const std::string_view item = Trim(f.substr(0, semi));
    double v = 0;
    const auto [end, ec] = std::from_chars(item.data(), item.data() + item.size(), v);
    if (item.empty() || ec != std::errc() || end != item.data() + item.size() ||
        !std::isfinite(v)) {
      csv.FailColumn(c, "not a list of numbers separated by ';': " + Quoted(csv.Field(c)));
    }
    if (!out.empty() && !(v > out.back())) {
      csv.FailColumn(c, "lane markings must increase: " + Quoted(csv.Field(c)));
    }
    out.push_back(v);
    if (semi == std::string_view::npos) break;
    f.remove_prefix(semi + 1);
  }
  if (out.size() == 1) csv.FailColumn(c, "one lane marking bounds no lane");
  return out;
}

constexpr std::int64_t kMaxFrame = 100'000'000;                // ~46 days at 25 Hz
constexpr double kMinFrameRate = 1.0, kMaxFrameRate = 1000.0;  // Hz
constexpr double kMaxCoordinate = 1e5;                         // m: a drone image is ~0.4 km
constexpr double kMaxSize = 100.0;                             // m, a bounding box side
constexpr double kMaxRate = 1e3;                               // m/s and m/s^2

// Sorts `items` by `key` where the file was not in order, refusing a repeated key with the lines
// of both rows (`lines[i]`: the line of items[i]; `what(item)` names it).
template <typename T, typename Key, typename What>
void SortRefusingDuplicates(std::vector<T>& items, const std::vector<std::size_t>& lines,
                            std::string_view source, Key key, What what) {
  std::vector<std::size_t> order(items.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return key(items[a]) < key(items[b]); });
  for (std::size_t i = 1; i < order.size(); ++i) {
    if (key(items[order[i]]) == key(items[order[i - 1]])) {
      throw FileError(std::string(source), lines[order[i]],
                      "duplicate " + what(items[order[i]]) + " (first at line " +
                          std::to_string(lines[order[i - 1]]) + ")");
    }
  }
  std::vector<T> sorted;
  sorted.reserve(items.size());
  for (const std::size_t i : order) sorted.push_back(items[i]);
  items = std::move(sorted);
}

// ---- Resampling and the road frame ----------------------------------------------------------

// Where one driving direction's road frame sits in image axes.
struct DirectionFrame {
  int direction = 0;          // 1: towards -x; 2: towards +x
  double x_lo = 0, x_hi = 0;  // image x span of the recording
  double median_y = 0;        // image y of the marking next to the median

  double S(double x_centre) const { return direction == 2 ? x_centre - x_lo : x_hi - x_centre; }
  double D(double y_centre) const {
    return direction == 2 ? median_y - y_centre : y_centre - median_y;
  }
  double Vs(double vx) const { return direction == 2 ? vx : -vx; }
  double Vd(double vy) const { return direction == 2 ? -vy : vy; }
};

Road DirectionRoad(const std::string& location, const DirectionFrame& f,
                   const std::vector<double>& markings) {
  // Markings in image y, increasing. Lane 1 is next to the median: the first pair of the lower
  // markings, the last pair of the upper ones.
  const std::size_t n = markings.size();
  const double length = std::max(f.x_hi - f.x_lo, 1.0);
  std::vector<Lane> lanes;
  for (std::size_t k = 1; k < n; ++k) {
    const double a = f.direction == 2 ? markings[k - 1] : markings[n - k - 1];
    const double b = f.direction == 2 ? markings[k] : markings[n - k];
    Lane lane;
    lane.id = static_cast<int>(k);
    lane.kind = LaneKind::kMain;
    lane.s_begin = 0.0;
    lane.s_end = length;
    lane.centre_offset = PiecewiseLinear(f.D(0.5 * (a + b)));
    lane.width = PiecewiseLinear(b - a);
    lanes.push_back(std::move(lane));
  }
  return Road(location, Polyline::Straight({0.0, 0.0}, 0.0, length), std::move(lanes));
}

// One run of consecutive file frames of a vehicle, resampled onto the 10 Hz grid.
void AppendSegment(std::span<const HighDTrackRow> rows, double frame_rate, const DirectionFrame& f,
                   const HighDTrackMeta& meta, int segment, const Road& road,
                   std::vector<Track>& out) {
  const double h = 1.0 / frame_rate;
  const auto time_of = [&](std::int32_t frame) { return (frame - 1) * h; };
  const double t0 = time_of(rows.front().frame);
  const double t1 = time_of(rows.back().frame);
  // Grid frame k is at (k - 1) * 0.1 s; a grid time within 1e-9 s of a file frame is on it.
  constexpr double kEps = 1e-9;
  const auto k_first = static_cast<std::int64_t>(std::ceil(t0 / kFrameSeconds - kEps)) + 1;
  const auto k_last = static_cast<std::int64_t>(std::floor(t1 / kFrameSeconds + kEps)) + 1;
  if (k_last < k_first) return;  // too short to hold a grid frame

  Track track;
  track.vehicle_id = meta.id;
  track.segment = segment;
  track.length = meta.width;
  track.width = meta.height;
  track.vehicle_class = meta.truck ? 3 : 2;
  track.points.reserve(static_cast<std::size_t>(k_last - k_first + 1));
  std::size_t i = 0;
  double heading = 0.0;
  for (std::int64_t k = k_first; k <= k_last; ++k) {
    const double t = static_cast<double>(k - 1) * kFrameSeconds;
    while (i + 2 < rows.size() && time_of(rows[i + 1].frame) <= t + kEps) ++i;
    const HighDTrackRow& a = rows[i];
    const HighDTrackRow& b = rows[std::min(i + 1, rows.size() - 1)];
    const double u = &a == &b ? 0.0 : std::clamp((t - time_of(a.frame)) / h, 0.0, 1.0);
    // Cubic Hermite basis and its derivative (per unit u).
    const double u2 = u * u, u3 = u2 * u;
    const double h00 = 2 * u3 - 3 * u2 + 1, h10 = u3 - 2 * u2 + u;
    const double h01 = -2 * u3 + 3 * u2, h11 = u3 - u2;
    const double d00 = 6 * u2 - 6 * u, d10 = 3 * u2 - 4 * u + 1;
    const double d01 = -6 * u2 + 6 * u, d11 = 3 * u2 - 2 * u;
    const auto pos = [&](double pa, double va, double pb, double vb) {
      return h00 * pa + h10 * h * va + h01 * pb + h11 * h * vb;
    };
    const auto vel = [&](double pa, double va, double pb, double vb) {
      return (d00 * pa + d10 * h * va + d01 * pb + d11 * h * vb) / h;
    };
    const double xa = a.x + 0.5 * a.width, xb = b.x + 0.5 * b.width;
    const double ya = a.y + 0.5 * a.height, yb = b.y + 0.5 * b.height;
    TrackPoint p;
    p.frame = static_cast<std::int32_t>(k);
    p.x = f.S(pos(xa, a.vx, xb, b.vx));
    p.y = f.D(pos(ya, a.vy, yb, b.vy));
    p.vx = f.Vs(vel(xa, a.vx, xb, b.vx));
    p.vy = f.Vd(vel(ya, a.vy, yb, b.vy));
    p.ax = f.Vs(a.ax + u * (b.ax - a.ax));
    p.ay = f.Vd(a.ay + u * (b.ay - a.ay));
    if (std::hypot(p.vx, p.vy) > 0.5) heading = std::atan2(p.vy, p.vx);
    p.heading = heading;
    p.lane_id = road.LaneAt(p.x, p.y).value_or(0);
    track.points.push_back(p);
  }
  out.push_back(std::move(track));
}

}  // namespace

HighDRecordingMeta ParseHighDRecordingMeta(std::string_view text, std::string_view source) {
  CsvReader csv(text, source);
  const int id = csv.Require("id"), rate = csv.Require("frameRate");
  const int upper = csv.Require("upperLaneMarkings"), lower = csv.Require("lowerLaneMarkings");
  const int location = csv.Column("locationId"), limit = csv.Column("speedLimit");
  const int duration = csv.Column("duration"), vehicles = csv.Column("numVehicles");
  const int cars = csv.Column("numCars"), trucks = csv.Column("numTrucks");
  if (!csv.Next()) csv.Fail("no data row");
  HighDRecordingMeta m;
  m.id = csv.Int32(id, 0, 1'000'000);
  m.frame_rate = csv.Bounded(rate, kMinFrameRate, kMaxFrameRate);
  if (location >= 0) m.location_id = csv.Int32(location, 0, 1'000'000);
  if (limit >= 0) m.speed_limit = csv.Double(limit);
  if (duration >= 0) m.duration = csv.Double(duration);
  if (vehicles >= 0) m.num_vehicles = csv.Int32(vehicles, 0, 100'000'000);
  if (cars >= 0) m.num_cars = csv.Int32(cars, 0, 100'000'000);
  if (trucks >= 0) m.num_trucks = csv.Int32(trucks, 0, 100'000'000);
  m.upper_lane_markings = ParseMarkings(csv, upper);
  m.lower_lane_markings = ParseMarkings(csv, lower);
  if (csv.Next()) csv.Fail("a recording meta file holds one data row");
  return m;
}

std::vector<HighDTrackMeta> ParseHighDTracksMeta(std::string_view text, std::string_view source) {
  CsvReader csv(text, source);
  const int id = csv.Require("id"), width = csv.Require("width"), height = csv.Require("height");
  const int initial = csv.Require("initialFrame"), final_frame = csv.Require("finalFrame");
  const int cls = csv.Require("class"), direction = csv.Require("drivingDirection");
  const int frames = csv.Column("numFrames"), changes = csv.Column("numLaneChanges");
  std::vector<HighDTrackMeta> out;
  std::vector<std::size_t> lines;
  bool sorted = true;
  while (csv.Next()) {
    HighDTrackMeta m;
    m.id = csv.Int(id);
    if (m.id < 0) csv.FailColumn(id, "negative id");
    m.width = csv.Size(width, kMaxSize);
    m.height = csv.Size(height, kMaxSize);
    m.initial_frame = csv.Int32(initial, 0, kMaxFrame);
    m.final_frame = csv.Int32(final_frame, m.initial_frame, kMaxFrame);
    if (frames >= 0) m.num_frames = csv.Int32(frames, 0, kMaxFrame);
    if (changes >= 0) m.num_lane_changes = csv.Int32(changes, 0, 1'000'000);
    const std::string_view c = csv.Field(cls);
    if (EqualsIgnoreCase(c, "Truck")) {
      m.truck = true;
    } else if (!EqualsIgnoreCase(c, "Car")) {
      csv.FailColumn(cls, "unknown class " + Quoted(c) + " (Car or Truck)");
    }
    m.driving_direction = csv.Int32(direction, 1, 2);
    sorted = sorted && (out.empty() || out.back().id < m.id);
    out.push_back(m);
    lines.push_back(csv.line());
  }
  if (!sorted) {
    SortRefusingDuplicates(
        out, lines, source, [](const HighDTrackMeta& m) { return m.id; },
        [](const HighDTrackMeta& m) { return "id " + std::to_string(m.id); });
  }
  return out;
}

std::vector<HighDTrackRow> ParseHighDTracks(std::string_view text, std::string_view source) {
  CsvReader csv(text, source);
  const int frame = csv.Require("frame"), id = csv.Require("id");
  const int x = csv.Require("x"), y = csv.Require("y");
  const int width = csv.Require("width"), height = csv.Require("height");
  const int vx = csv.Require("xVelocity"), vy = csv.Require("yVelocity");
  const int ax = csv.Column("xAcceleration"), ay = csv.Column("yAcceleration");
  const int lane = csv.Column("laneId");
  std::vector<HighDTrackRow> out;
  out.reserve(text.size() / 160);  // a release row is ~150-200 bytes
  std::vector<std::size_t> lines;
  bool sorted = true;
  while (csv.Next()) {
    HighDTrackRow r;
    r.frame = csv.Int32(frame, 0, kMaxFrame);
    r.id = csv.Int(id);
    if (r.id < 0) csv.FailColumn(id, "negative id");
    r.x = csv.Bounded(x, -kMaxCoordinate, kMaxCoordinate);
    r.y = csv.Bounded(y, -kMaxCoordinate, kMaxCoordinate);
    r.width = csv.Size(width, kMaxSize);
    r.height = csv.Size(height, kMaxSize);
    r.vx = csv.Bounded(vx, -kMaxRate, kMaxRate);
    r.vy = csv.Bounded(vy, -kMaxRate, kMaxRate);
    if (ax >= 0) r.ax = csv.Bounded(ax, -kMaxRate, kMaxRate);
    if (ay >= 0) r.ay = csv.Bounded(ay, -kMaxRate, kMaxRate);
    if (lane >= 0) r.lane_id = csv.Int32(lane, -1'000, 1'000);
    if (!out.empty()) {
      const HighDTrackRow& p = out.back();
      sorted = sorted && (p.id < r.id || (p.id == r.id && p.frame < r.frame));
    }
    out.push_back(r);
    lines.push_back(csv.line());
  }
  if (!sorted) {
    SortRefusingDuplicates(
        out, lines, source, [](const HighDTrackRow& r) { return std::pair(r.id, r.frame); },
        [](const HighDTrackRow& r) {
          return "row for id " + std::to_string(r.id) + " frame " + std::to_string(r.frame);
        });
  }
  return out;
}

bool IsHighDTracksHeader(std::string_view first_line) {
  if (first_line.starts_with("\xEF\xBB\xBF")) first_line.remove_prefix(3);
  std::vector<std::string_view> fields;
  SplitFields(first_line, fields);
  const auto has = [&](std::string_view name) {
    return std::any_of(fields.begin(), fields.end(),
                       [&](std::string_view f) { return EqualsIgnoreCase(f, name); });
  };
  return has("frame") && has("id") && has("x") && has("y") && has("xVelocity") && has("yVelocity");
}

namespace {
std::string MetaPath(const std::string& tracks_path, const char* suffix) {
  for (const std::string_view ending : {"_tracks.csv.gz", "_tracks.csv"}) {
    if (tracks_path.ends_with(ending)) {
      return tracks_path.substr(0, tracks_path.size() - ending.size()) + suffix;
    }
  }
  throw InputError(tracks_path +
                   ": a highD tracks file is named NN_tracks.csv or NN_tracks.csv.gz (its meta "
                   "files are found by that name)");
}
}  // namespace

std::string HighDRecordingMetaPath(const std::string& tracks_path) {
  return MetaPath(tracks_path, "_recordingMeta.csv");
}
std::string HighDTracksMetaPath(const std::string& tracks_path) {
  return MetaPath(tracks_path, "_tracksMeta.csv");
}

HighDTable ReadHighD(const std::string& tracks_path) {
  HighDTable t;
  t.source = tracks_path;
  const std::string meta_path = HighDRecordingMetaPath(tracks_path);
  const std::string tracks_meta_path = HighDTracksMetaPath(tracks_path);
  t.meta = ParseHighDRecordingMeta(ReadWholeFile(meta_path), meta_path);
  t.tracks_meta = ParseHighDTracksMeta(ReadWholeFile(tracks_meta_path), tracks_meta_path);
  t.rows = ParseHighDTracks(ReadWholeFile(tracks_path), tracks_path);
  // Rows and tracksMeta must describe the same vehicles.
  std::size_t m = 0;
  for (std::size_t i = 0; i < t.rows.size(); ++i) {
    const HighDTrackRow& r = t.rows[i];
    while (m < t.tracks_meta.size() && t.tracks_meta[m].id < r.id) ++m;
    if (m == t.tracks_meta.size() || t.tracks_meta[m].id != r.id) {
      throw FileError(tracks_path, 0,
                      "vehicle " + std::to_string(r.id) + " is not in " + tracks_meta_path);
    }
    const HighDTrackMeta& tm = t.tracks_meta[m];
    if (r.frame < tm.initial_frame || r.frame > tm.final_frame) {
      throw FileError(tracks_path, 0,
                      "vehicle " + std::to_string(r.id) + " frame " + std::to_string(r.frame) +
                          " is outside its frames " + std::to_string(tm.initial_frame) + ".." +
                          std::to_string(tm.final_frame) + " in " + tracks_meta_path);
    }
  }
  return t;
}

std::vector<Recording> BuildHighDRecordings(const HighDTable& table) {
  if (table.rows.empty()) throw InputError(table.source + ": no trajectory rows");
  double x_lo = table.rows.front().x, x_hi = x_lo;
  for (const HighDTrackRow& r : table.rows) {
    x_lo = std::min(x_lo, r.x);
    x_hi = std::max(x_hi, r.x + r.width);
  }
  std::vector<Recording> out;
  for (const int direction : {1, 2}) {
    const std::vector<double>& markings =
        direction == 1 ? table.meta.upper_lane_markings : table.meta.lower_lane_markings;
    DirectionFrame frame;
    frame.direction = direction;
    frame.x_lo = x_lo;
    frame.x_hi = x_hi;
    Recording rec;
    rec.format = RecordingFormat::kHighD;
    rec.driving_direction = direction;
    rec.source_frame_rate = table.meta.frame_rate;
    rec.source = table.source;
    rec.location = table.meta.location_id == kGeneratedHighDLocationId ? "highd-sim"
                   : table.meta.location_id < 0                        ? "highd"
                                                : "highd-" + std::to_string(table.meta.location_id);
    if (!markings.empty()) {
      frame.median_y = direction == 2 ? markings.front() : markings.back();
      rec.road = DirectionRoad(rec.location, frame, markings);
    }
    std::size_t r = 0;
    for (const HighDTrackMeta& meta : table.tracks_meta) {
      while (r < table.rows.size() && table.rows[r].id < meta.id) ++r;
      std::size_t end = r;
      while (end < table.rows.size() && table.rows[end].id == meta.id) ++end;
      if (meta.driving_direction != direction || end == r) {
        r = end;
        continue;
      }
      if (markings.empty()) {
        throw FileError(HighDRecordingMetaPath(table.source), 0,
                        "vehicle " + std::to_string(meta.id) + " drives in direction " +
                            std::to_string(direction) + ", which has no lane markings");
      }
      rec.rows += end - r;
      const std::span<const HighDTrackRow> rows(table.rows.data() + r, end - r);
      int segment = 0;
      std::size_t begin = 0;
      for (std::size_t i = 1; i <= rows.size(); ++i) {
        if (i < rows.size() && rows[i].frame == rows[i - 1].frame + 1) continue;
        AppendSegment(rows.subspan(begin, i - begin), table.meta.frame_rate, frame, meta, segment++,
                      rec.road, rec.tracks);
        begin = i;
      }
      r = end;
    }
    if (rec.tracks.empty()) continue;
    rec.first_frame = rec.tracks.front().first_frame();
    rec.last_frame = rec.tracks.front().last_frame();
    for (const Track& t : rec.tracks) {
      rec.first_frame = std::min(rec.first_frame, t.first_frame());
      rec.last_frame = std::max(rec.last_frame, t.last_frame());
    }
    out.push_back(std::move(rec));
  }
  if (out.empty()) throw InputError(table.source + ": no vehicle track long enough for 10 Hz");
  return out;
}

}  // namespace mpdm
