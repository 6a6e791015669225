#include "mpdm/calibration/car_following_data.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <iterator>
#include <numeric>
#include <sstream>

#include "csv_fields.h"
#include "mpdm/common/error.h"
#include "mpdm/common/smoothing.h"
#include "mpdm/common/units.h"

namespace mpdm {
namespace {

constexpr int kDtwOwnFields = 8;  // id, type, start lane, time stamp, y, calc. speed, speed, acc.

using calibration_internal::SplitFields;
using calibration_internal::Trim;

class LineParser {
 public:
  LineParser(std::string_view source, std::size_t line) : source_(source), line_(line) {}

  double Double(std::string_view field, const char* name) const {
    double v = 0;
    const auto [end, ec] = std::from_chars(field.data(), field.data() + field.size(), v);
    if (field.empty() || ec != std::errc() || end != field.data() + field.size() ||
        !std::isfinite(v)) {
      Fail(std::string("column ") + name + ": '" + std::string(field) + "' is not a number");
    }
    return v;
  }

  std::int64_t Int(std::string_view field, const char* name) const {
    std::int64_t v = 0;
    const auto [end, ec] = std::from_chars(field.data(), field.data() + field.size(), v);
    if (field.empty() || ec != std::errc() || end != field.data() + field.size()) {
      Fail(std::string("column ") + name + ": '" + std::string(field) + "' is not an integer");
    }
    return v;
  }

  [[noreturn]] void Fail(const std::string& reason) const {
    throw FileError(std::string(source_), line_, reason);
  }

 private:
  std::string_view source_;
  std::size_t line_;
};

bool NoNeighbour(std::int64_t id) { return id == -1 || id == 0; }

bool TryInt(std::string_view field, std::int64_t* v) {
  const auto [end, ec] = std::from_chars(field.data(), field.data() + field.size(), *v);
  return !field.empty() && ec == std::errc() && end == field.data() + field.size();
}

// The widths (4 or 5 fields) of the preceding and following groups that make up the row: a
// group without a neighbour is written short ("-1,0,0,0"), a full one has 5 fields.
bool NeighbourLayout(const std::vector<std::string_view>& f, const LineParser& p, int* lp,
                     int* lf) {
  const int n = static_cast<int>(f.size());
  const std::int64_t pre = p.Int(f[kDtwOwnFields], "preceeding_vehicle_id");
  const int first = NoNeighbour(pre) ? 4 : 5;
  for (int a : {first, 9 - first}) {
    if (a == 4 && !NoNeighbour(pre)) continue;
    const int b = n - kDtwOwnFields - a;
    if (b != 4 && b != 5) continue;
    std::int64_t fol = 0;
    if (!TryInt(f[static_cast<std::size_t>(kDtwOwnFields + a)], &fol)) continue;
    if (b == 4 && !NoNeighbour(fol)) continue;
    *lp = a;
    *lf = b;
    return true;
  }
  return false;
}

void ParseNeighbour(const std::vector<std::string_view>& f, std::size_t at, int width,
                    const LineParser& p, const char* what, std::int64_t* id, double* y,
                    double* calc_speed, double* speed, double* acc) {
  *id = p.Int(f[at], what);
  if (width == 5) {
    *y = p.Double(f[at + 1], "local_y");
    *calc_speed = p.Double(f[at + 2], "calculated speed");
    *speed = p.Double(f[at + 3], "speed");
    *acc = p.Double(f[at + 4], "acceleration");
  } else {
    for (std::size_t k = at + 1; k < at + 4; ++k) p.Double(f[k], "neighbour field");
    *y = *calc_speed = *speed = *acc = 0;
  }
}

// Positions (m) -> speeds (m/s) by the recordings' smoothing rule.
std::vector<double> Derivative(const std::vector<double>& x, double dt, int half_window) {
  return SmoothSavitzkyGolay(x, dt, half_window).rate;
}

std::size_t MinSamples(const CarFollowingOptions& options, double dt) {
  return static_cast<std::size_t>(std::ceil(options.min_duration_s / dt - 1e-9)) + 1;
}

}  // namespace

DtwTable ParseDtw(std::string_view text, std::string_view source) {
  DtwTable table;
  table.source = std::string(source);
  std::size_t pos = 0;
  std::size_t line_no = 0;
  bool header_seen = false;
  bool in_vehicle = false;  // between a row with an id and the next blank line
  DtwRow current;           // carries id, type and start lane to continuation rows
  while (pos < text.size()) {
    const std::size_t nl = text.find('\n', pos);
    const std::string_view raw =
        text.substr(pos, nl == std::string_view::npos ? std::string_view::npos : nl - pos);
    pos = nl == std::string_view::npos ? text.size() : nl + 1;
    ++line_no;
    const std::string_view line = Trim(raw);
    const LineParser p(source, line_no);
    if (!header_seen) {
      if (line.substr(0, 10) != "vehicle_id") {
        p.Fail("not a DTW car-following file: the header must start with 'vehicle_id'");
      }
      header_seen = true;
      continue;
    }
    if (line.empty()) {
      in_vehicle = false;
      continue;
    }
    const std::vector<std::string_view> f = SplitFields(line);
    if (f.size() < 16 || f.size() > 18) {
      p.Fail("expected 16 to 18 fields, found " + std::to_string(f.size()));
    }
    DtwRow row;
    row.line = line_no;
    if (!f[0].empty()) {
      current.vehicle_id = p.Int(f[0], "vehicle_id");
      current.vehicle_type = static_cast<int>(p.Int(f[1], "vehicle_type"));
      current.start_lane = static_cast<int>(p.Int(f[2], "start_lane"));
      in_vehicle = true;
      ++table.vehicles;
    } else if (!in_vehicle) {
      p.Fail("row without vehicle_id at the start of a vehicle block");
    }
    row.vehicle_id = current.vehicle_id;
    row.vehicle_type = current.vehicle_type;
    row.start_lane = current.start_lane;
    row.time_stamp = p.Int(f[3], "time stamp");
    row.local_y_ft = p.Double(f[4], "local_y");
    row.calculated_speed_mph = p.Double(f[5], "calculated speed");
    row.speed_mph = p.Double(f[6], "speed");
    row.acceleration = p.Double(f[7], "acceleration");
    int lp = 0, lf = 0;
    if (!NeighbourLayout(f, p, &lp, &lf)) {
      p.Fail("the " + std::to_string(f.size()) +
             " fields do not split into preceding and following vehicle groups");
    }
    ParseNeighbour(f, kDtwOwnFields, lp, p, "preceeding_vehicle_id", &row.preceding_id,
                   &row.preceding_local_y_ft, &row.preceding_calculated_speed_mph,
                   &row.preceding_speed_mph, &row.preceding_acceleration);
    ParseNeighbour(f, static_cast<std::size_t>(kDtwOwnFields + lp), lf, p, "following_vehicle_id",
                   &row.following_id, &row.following_local_y_ft,
                   &row.following_calculated_speed_mph, &row.following_speed_mph,
                   &row.following_acceleration);
    table.rows.push_back(row);
  }
  if (!header_seen) throw FileError(std::string(source), 0, "empty file");
  return table;
}

DtwTable ReadDtwFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw FileError(path, 0, "cannot open");
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return ParseDtw(text, path);
}

std::vector<CarFollowingEpisode> DtwEpisodes(const DtwTable& table,
                                             const CarFollowingOptions& options) {
  constexpr double kDt = kFrameSeconds;  // the files' time stamps are in frames
  const std::size_t min_samples = MinSamples(options, kDt);
  std::vector<CarFollowingEpisode> out;
  const auto emit = [&](std::size_t begin, std::size_t end) {
    if (end - begin < min_samples) return;
    CarFollowingEpisode e;
    e.source = table.source;
    e.follower_id = table.rows[begin].vehicle_id;
    e.leader_id = table.rows[begin].preceding_id;
    e.first_time = table.rows[begin].time_stamp;
    e.dt = kDt;
    e.leader_length_m = options.leader_length_m;
    std::vector<double> leader_front;
    for (std::size_t i = begin; i < end; ++i) {
      e.follower_x.push_back(table.rows[i].local_y_ft * kFeetToMeters);
      leader_front.push_back(table.rows[i].preceding_local_y_ft * kFeetToMeters);
    }
    e.follower_v = Derivative(e.follower_x, kDt, options.smoothing_half_window);
    e.leader_v = Derivative(leader_front, kDt, options.smoothing_half_window);
    for (double x : leader_front) e.leader_x.push_back(x - options.leader_length_m);
    out.push_back(std::move(e));
  };
  const auto usable = [&](const DtwRow& r) {
    return !NoNeighbour(r.preceding_id) &&
           (r.preceding_local_y_ft - r.local_y_ft) * kFeetToMeters > options.leader_length_m;
  };
  std::size_t begin = 0;
  for (std::size_t i = 0; i <= table.rows.size(); ++i) {
    const bool cut = i == table.rows.size() || !usable(table.rows[i]) ||
                     (i > begin && (table.rows[i].vehicle_id != table.rows[i - 1].vehicle_id ||
                                    table.rows[i].preceding_id != table.rows[i - 1].preceding_id ||
                                    table.rows[i].time_stamp != table.rows[i - 1].time_stamp + 1));
    if (!cut) continue;
    if (i > begin) emit(begin, i);
    // A row that cut because of a change (not unusable) starts the next episode.
    begin = i < table.rows.size() && usable(table.rows[i]) ? i : i + 1;
  }
  return out;
}

std::vector<CarFollowingEpisode> HeadwayEpisodes(const NgsimTable& table,
                                                 const CarFollowingOptions& options) {
  if (!table.Has(NgsimColumn::kSpaceHeadway)) {
    throw InputError(table.source + ": no Space_Headway column, no leader can be reconstructed");
  }
  const double dt = kFrameSeconds;
  const std::size_t min_samples = MinSamples(options, dt);
  const auto margin = static_cast<std::ptrdiff_t>(std::lround(options.lane_change_margin_s / dt));

  std::vector<std::size_t> order(table.rows.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    const NgsimRow& ra = table.rows[a];
    const NgsimRow& rb = table.rows[b];
    if (ra.location != rb.location) return ra.location < rb.location;
    if (ra.vehicle_id != rb.vehicle_id) return ra.vehicle_id < rb.vehicle_id;
    return ra.frame_id < rb.frame_id;
  });

  std::vector<CarFollowingEpisode> out;
  // One contiguous run of frames of one vehicle at a time.
  std::size_t run_begin = 0;
  for (std::size_t i = 1; i <= order.size(); ++i) {
    if (i < order.size()) {
      const NgsimRow& r = table.rows[order[i]];
      const NgsimRow& q = table.rows[order[i - 1]];
      if (r.location == q.location && r.vehicle_id == q.vehicle_id &&
          r.frame_id == q.frame_id + 1) {
        continue;
      }
    }
    const std::span<const std::size_t> run(order.data() + run_begin, i - run_begin);
    run_begin = i;
    if (run.size() < min_samples) continue;
    const std::size_t n = run.size();

    // Frames that belong to the follower's own lane changes.
    std::vector<double> lateral(n);
    std::vector<int> lane(n);
    for (std::size_t k = 0; k < n; ++k) {
      const double local_x = table.rows[run[k]].local_x;
      lateral[k] = local_x * kFeetToMeters;
      lane[k] = static_cast<int>(std::floor(local_x / options.lane_width_ft));
    }
    const std::vector<double> lateral_speed =
        Derivative(lateral, dt, options.smoothing_half_window);
    std::vector<bool> excluded(n, false);
    for (std::size_t k = 0; k < n; ++k) {
      if (std::fabs(lateral_speed[k]) > options.max_lateral_speed_mps) excluded[k] = true;
      if (k > 0 && lane[k] != lane[k - 1]) {
        const auto c = static_cast<std::ptrdiff_t>(k);
        for (std::ptrdiff_t j = std::max<std::ptrdiff_t>(0, c - margin);
             j < std::min<std::ptrdiff_t>(static_cast<std::ptrdiff_t>(n), c + margin); ++j) {
          excluded[static_cast<std::size_t>(j)] = true;
        }
      }
    }

    const auto usable = [&](std::size_t k) {
      const NgsimRow& r = table.rows[run[k]];
      return !excluded[k] && r.space_headway * kFeetToMeters > options.leader_length_m;
    };
    const auto emit = [&](std::size_t b, std::size_t e) {
      if (e - b < min_samples) return;
      CarFollowingEpisode ep;
      ep.source = table.source;
      ep.follower_id = table.rows[run[b]].vehicle_id;
      ep.first_time = table.rows[run[b]].frame_id;
      ep.dt = dt;
      ep.leader_length_m = options.leader_length_m;
      std::vector<double> leader_front;
      for (std::size_t k = b; k < e; ++k) {
        const NgsimRow& r = table.rows[run[k]];
        ep.follower_x.push_back(r.local_y * kFeetToMeters);
        leader_front.push_back((r.local_y + r.space_headway) * kFeetToMeters);
      }
      ep.follower_v = Derivative(ep.follower_x, dt, options.smoothing_half_window);
      ep.leader_v = Derivative(leader_front, dt, options.smoothing_half_window);
      for (double x : leader_front) ep.leader_x.push_back(x - options.leader_length_m);
      out.push_back(std::move(ep));
    };
    std::size_t b = 0;
    for (std::size_t k = 0; k <= n; ++k) {
      const bool cut = k == n || !usable(k) ||
                       (k > b && std::fabs(table.rows[run[k]].space_headway -
                                           table.rows[run[k - 1]].space_headway) *
                                         kFeetToMeters >
                                     options.leader_jump_m);
      if (!cut) continue;
      if (k > b) emit(b, k);
      b = k < n && usable(k) ? k : k + 1;
    }
  }
  return out;
}

}  // namespace mpdm
