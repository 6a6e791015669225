#include "mpdm/common/lane_estimation.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include "mpdm/common/error.h"

namespace mpdm {
namespace {

const std::vector<LocationProfile>& Profiles() {
  static const std::vector<LocationProfile> profiles = {
      {"us-101", 5, {{6, LaneKind::kAuxiliary}, {7, LaneKind::kOnRamp}, {8, LaneKind::kOffRamp}}},
      {"i-80", 6, {{7, LaneKind::kOnRamp}}},
      {"highd", 3, {}},  // the generator's highD-like scenarios (highd-sim); no ramps
  };
  return profiles;
}

LaneKind KindOf(const LocationProfile* profile, int lane_id) {
  if (profile == nullptr || lane_id <= profile->main_lanes) return LaneKind::kMain;
  for (const auto& [id, kind] : profile->other_lanes) {
    if (id == lane_id) return kind;
  }
  return LaneKind::kAuxiliary;
}

double Median(std::vector<double>& v) {
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

// Kernel density of the lateral position l = -y (to the right of the left edge), on a 5 cm grid.
class LateralDensity {
 public:
  LateralDensity(std::span<const LaneSample> samples, double kernel_m) {
    double hi = -std::numeric_limits<double>::infinity();
    lo_ = -hi;
    for (const LaneSample& p : samples) {
      lo_ = std::min(lo_, -p.y);
      hi = std::max(hi, -p.y);
    }
    const int half = static_cast<int>(std::ceil(3 * kernel_m / kBin));
    lo_ -= (half + 1) * kBin;
    const int n = static_cast<int>(std::ceil((hi - lo_) / kBin)) + half + 2;
    std::vector<double> hist(static_cast<std::size_t>(n), 0.0);
    for (const LaneSample& p : samples) hist[Bin(-p.y)] += 1.0;
    density_.assign(hist.size(), 0.0);
    for (int k = -half; k <= half; ++k) {
      const double w = std::exp(-0.5 * std::pow(k * kBin / kernel_m, 2));
      for (int i = std::max(0, -k); i < n && i + k < n; ++i) {
        density_[static_cast<std::size_t>(i)] += w * hist[static_cast<std::size_t>(i + k)];
      }
    }
  }
  double lo() const { return lo_; }
  double hi() const { return lo_ + kBin * static_cast<double>(density_.size()); }
  double At(double l) const {
    const double u = (l - lo_) / kBin;
    if (u < 0 || u >= static_cast<double>(density_.size())) return 0.0;
    return density_[static_cast<std::size_t>(u)];
  }
  // Local maxima within +-1 m (half a narrow lane) holding at least 3 % of the top.
  std::vector<double> Peaks() const {
    const double top = *std::max_element(density_.begin(), density_.end());
    const int n = static_cast<int>(density_.size()), reach = static_cast<int>(1.0 / kBin);
    std::vector<double> peaks;
    for (int i = 0; i < n; ++i) {
      const double v = density_[static_cast<std::size_t>(i)];
      if (v < 0.03 * top) continue;
      bool is_max = true;
      for (int k = std::max(0, i - reach); k <= std::min(n - 1, i + reach) && is_max; ++k) {
        const double w = density_[static_cast<std::size_t>(k)];
        is_max = w < v || (w == v && k >= i);
      }
      if (is_max) peaks.push_back(lo_ + (i + 0.5) * kBin);
    }
    return peaks;
  }

 private:
  static constexpr double kBin = 0.05;
  std::size_t Bin(double l) const { return static_cast<std::size_t>((l - lo_) / kBin); }
  double lo_ = 0;
  std::vector<double> density_;
};

// The regular lattice c1 + k w, k < lanes, that collects the most density: robust where a few
// vehicles make spurious peaks, and it keeps the numbering (lane 1 leftmost) right.
// Lane 1's centre lies within [leftmost - 0.5 m, leftmost + 2.5 m] of the leftmost samples (the
// 1st percentile `leftmost`), which also settles the ties of a site with empty outer lanes.
std::vector<double> FitLattice(const LateralDensity& density, std::span<const double> lateral,
                               int lanes, double leftmost) {
  double best = -1, best_c1 = leftmost, best_w = 3.66;
  for (double w = 3.2; w <= 4.2; w += 0.005) {
    for (double c1 = leftmost - 0.5; c1 <= leftmost + 2.5; c1 += 0.01) {
      double sum = 0;
      for (int k = 0; k < lanes; ++k) sum += density.At(c1 + k * w);
      if (sum > best) {
        best = sum;
        best_c1 = c1;
        best_w = w;
      }
    }
  }
  // The grid's answer is flat to a few centimetres per lane; a least-squares fit of l = c1 + k w
  // to the samples near the lattice removes the error that would add up over five lanes.
  for (int pass = 0; pass < 2 && lanes > 1; ++pass) {
    double n = 0, sk = 0, sl = 0, skk = 0, skl = 0;
    for (double l : lateral) {
      const double u = (l - best_c1) / best_w;
      const long k = std::lround(u);
      if (k < 0 || k >= lanes || std::abs(u - static_cast<double>(k)) > 0.35) continue;
      n += 1, sk += static_cast<double>(k), sl += l;
      skk += static_cast<double>(k * k), skl += static_cast<double>(k) * l;
    }
    const double det = n * skk - sk * sk;
    if (det <= 0) break;
    const double w = (n * skl - sk * sl) / det;
    if (w < 3.2 || w > 4.2) break;
    best_w = w;
    best_c1 = (sl - w * sk) / n;
  }
  std::vector<double> centres;
  for (int k = 0; k < lanes; ++k) centres.push_back(best_c1 + k * best_w);
  return centres;
}

struct Bins {
  double x0 = 0, width = 30;
  int count = 1;
  int Of(double x) const { return std::clamp(static_cast<int>((x - x0) / width), 0, count - 1); }
  double Centre(int b) const { return x0 + (b + 0.5) * width; }
};

// A lane's lateral centre (to the right of the left edge) per bin, NaN where unresolved, and the
// first and last bin where the lane was seen.
struct LaneTrace {
  std::vector<double> centre;
  int first = 0, last = 0;
  std::vector<double> width;  // per bin when known; else from the spacing of the centres
};
using LaneCentres = std::map<int, LaneTrace>;

// Fills unresolved bins linearly between resolved ones (held beyond the ends), then smooths
// with a 3-bin running median.
void FillAndSmooth(std::vector<double>& c) {
  const int n = static_cast<int>(c.size());
  int prev = -1;
  for (int b = 0; b < n; ++b) {
    const double v = c[static_cast<std::size_t>(b)];
    if (std::isnan(v)) continue;
    const double from = prev < 0 ? v : c[static_cast<std::size_t>(prev)];
    for (int g = prev + 1; g < b; ++g) {
      const double t = prev < 0 ? 1.0 : static_cast<double>(g - prev) / (b - prev);
      c[static_cast<std::size_t>(g)] = from + t * (v - from);
    }
    prev = b;
  }
  if (prev < 0) return;
  for (int g = prev + 1; g < n; ++g)
    c[static_cast<std::size_t>(g)] = c[static_cast<std::size_t>(prev)];
  const std::vector<double> raw = c;
  for (int b = 1; b + 1 < n; ++b) {
    std::vector<double> w{raw[static_cast<std::size_t>(b - 1)], raw[static_cast<std::size_t>(b)],
                          raw[static_cast<std::size_t>(b + 1)]};
    c[static_cast<std::size_t>(b)] = Median(w);
  }
}

// Median of each lane's samples per bin; `lane_of` gives a sample's lane (0: none).
template <typename LaneOf>
LaneCentres PerLaneMedians(std::span<const LaneSample> samples, const Bins& bins,
                           const LaneEstimationOptions& options, LaneOf lane_of) {
  std::map<int, std::vector<std::vector<double>>> grouped;
  for (const LaneSample& p : samples) {
    const int id = lane_of(p);
    if (id <= 0) continue;
    auto& per_bin = grouped[id];
    if (per_bin.empty()) per_bin.resize(static_cast<std::size_t>(bins.count));
    per_bin[static_cast<std::size_t>(bins.Of(p.x))].push_back(-p.y);
  }
  LaneCentres out;
  for (auto& [id, per_bin] : grouped) {
    LaneTrace trace{std::vector<double>(per_bin.size(), std::nan("")), -1, -1, {}};
    std::vector<double> all;
    for (int b = 0; b < bins.count; ++b) {
      auto& v = per_bin[static_cast<std::size_t>(b)];
      all.insert(all.end(), v.begin(), v.end());
      if (static_cast<int>(v.size()) < options.min_samples_per_bin) continue;
      trace.centre[static_cast<std::size_t>(b)] = Median(v);
      if (trace.first < 0) trace.first = b;
      trace.last = b;
    }
    if (static_cast<int>(all.size()) < options.min_samples_per_bin) continue;
    if (trace.first < 0) {
      // Too sparse to resolve along the road: one constant centre where it was seen.
      std::fill(trace.centre.begin(), trace.centre.end(), Median(all));
      trace.first = 0;
      trace.last = bins.count - 1;
    }
    FillAndSmooth(trace.centre);
    out[id] = std::move(trace);
  }
  return out;
}

// Known site without Lane_ID. Lanes are found by their dividing lines, where vehicles are not:
// a lane's centre is where vehicles are, but its samples are skewed (drivers keep away from the
// busier side), while the density minimum between two lanes is where the marking is.
//  1. The lattice c1 + k w fitted to the whole section numbers the lanes.
//  2. Each dividing line is the density minimum between two lattice centres over the whole
//     section (the lattice midpoint where both lanes are empty, or where there are fewer than
//     4,000 samples per lane), shifted per bin by the drift of the lanes' samples there.
//  3. Interior lanes span their two lines; the outer lanes are as wide as their neighbour.
LaneCentres LanesFromDividingLines(std::span<const LaneSample> samples, const Bins& bins,
                                   int main_lanes, const LaneEstimationOptions& options) {
  std::vector<double> lateral;
  for (const LaneSample& p : samples) lateral.push_back(-p.y);
  const auto p1 = lateral.begin() + static_cast<std::ptrdiff_t>(lateral.size() / 100);
  std::nth_element(lateral.begin(), p1, lateral.end());
  const LateralDensity whole(samples, options.kernel_m);
  const std::vector<double> lattice = FitLattice(whole, lateral, main_lanes, *p1);
  const double w = main_lanes > 1 ? lattice[1] - lattice[0] : 3.66;

  // The next lane right of the main lanes (US-101's auxiliary lane) when over 2 % of the
  // samples use its slot.
  const double next_centre = lattice.back() + w;
  std::size_t next_count = 0;
  for (double l : lateral) next_count += std::abs(l - next_centre) < w / 3 ? 1 : 0;
  const int lanes = main_lanes + (next_count * 50 >= samples.size() ? 1 : 0);

  const auto minimum_between = [&](const LateralDensity& density, int k) {
    // Line between lanes k+1 and k+2 (0-based slots k, k+1).
    const double lo = lattice[0] + (k + 0.25) * w, hi = lattice[0] + (k + 0.75) * w;
    double best = lo, best_v = std::numeric_limits<double>::infinity(), top = 0;
    for (double l = lo; l <= hi; l += 0.05) {
      const double v = density.At(l);
      top = std::max(top, v);
      if (v < best_v) best_v = v, best = l;
    }
    return top <= 0 ? lattice[0] + (k + 0.5) * w : best;
  };
  // A density minimum needs a few thousand samples per lane to stand out of the noise (a file of
  // a dozen vehicles has flat, ragged valleys); below that the lattice midpoints are better.
  const bool dense = samples.size() >= static_cast<std::size_t>(lanes) * 4000;
  std::vector<double> global_lines;
  for (int k = 0; k + 1 < lanes; ++k) {
    global_lines.push_back(dense ? minimum_between(whole, k) : lattice[0] + (k + 0.5) * w);
  }

  // Along the road the section drifts as a whole (NGSIM's Local_X is not exactly road-aligned):
  // per bin, the median over lanes of how far each lane's samples sit from that lane's median
  // over the section. Minima of sparse per-bin densities would be noise.
  std::vector<std::vector<LaneSample>> per_bin(static_cast<std::size_t>(bins.count));
  for (const LaneSample& p : samples) per_bin[static_cast<std::size_t>(bins.Of(p.x))].push_back(p);
  const auto slot_of = [&](double l) {
    const long k = std::lround((l - lattice[0]) / w);
    const bool near = std::abs(l - lattice[0] - static_cast<double>(k) * w) <= 0.35 * w;
    return k < 0 || k >= main_lanes || !near ? -1 : static_cast<int>(k);
  };
  std::vector<std::vector<double>> by_lane(static_cast<std::size_t>(main_lanes));
  for (double l : lateral) {
    if (const int k = slot_of(l); k >= 0) by_lane[static_cast<std::size_t>(k)].push_back(l);
  }
  std::vector<double> lane_median(static_cast<std::size_t>(main_lanes), std::nan(""));
  for (int k = 0; k < main_lanes; ++k) {
    auto& v = by_lane[static_cast<std::size_t>(k)];
    if (static_cast<int>(v.size()) >= options.min_samples_per_bin) {
      lane_median[static_cast<std::size_t>(k)] = Median(v);
    }
  }
  std::vector<double> shift(per_bin.size(), std::nan(""));
  for (std::size_t b = 0; b < per_bin.size(); ++b) {
    std::vector<std::vector<double>> here(static_cast<std::size_t>(main_lanes));
    for (const LaneSample& p : per_bin[b]) {
      if (const int k = slot_of(-p.y); k >= 0) here[static_cast<std::size_t>(k)].push_back(-p.y);
    }
    std::vector<double> offsets;
    for (int k = 0; k < main_lanes; ++k) {
      auto& v = here[static_cast<std::size_t>(k)];
      if (static_cast<int>(v.size()) < options.min_samples_per_bin) continue;
      if (std::isnan(lane_median[static_cast<std::size_t>(k)])) continue;
      offsets.push_back(Median(v) - lane_median[static_cast<std::size_t>(k)]);
    }
    if (!offsets.empty()) shift[b] = Median(offsets);
  }
  if (std::all_of(shift.begin(), shift.end(), [](double v) { return std::isnan(v); })) {
    std::fill(shift.begin(), shift.end(), 0.0);
  }
  FillAndSmooth(shift);
  std::vector<std::vector<double>> lines(global_lines.size(), std::vector<double>(per_bin.size()));
  for (std::size_t k = 0; k < lines.size(); ++k) {
    for (std::size_t b = 0; b < per_bin.size(); ++b) lines[k][b] = global_lines[k] + shift[b];
  }

  LaneCentres out;
  for (int id = 1; id <= lanes; ++id) {
    LaneTrace t{std::vector<double>(per_bin.size()), 0, bins.count - 1, {}};
    t.width.resize(per_bin.size());
    for (std::size_t b = 0; b < per_bin.size(); ++b) {
      const auto line = [&](int k) { return lines[static_cast<std::size_t>(k)][b]; };
      double left_edge, right_edge;
      if (lanes == 1) {
        left_edge = lattice[0] - 0.5 * w, right_edge = lattice[0] + 0.5 * w;
      } else if (id == 1) {
        right_edge = line(0);
        left_edge = right_edge - (lanes > 2 ? line(1) - line(0) : w);
      } else if (id == lanes) {
        left_edge = line(id - 2);
        right_edge = left_edge + (lanes > 2 ? line(id - 2) - line(id - 3) : w);
      } else {
        left_edge = line(id - 2), right_edge = line(id - 1);
      }
      t.centre[b] = 0.5 * (left_edge + right_edge);
      t.width[b] = right_edge - left_edge;
    }
    out[id] = std::move(t);
  }
  // The next lane exists where its slot holds samples.
  if (lanes > main_lanes) {
    LaneTrace& t = out[lanes];
    t.first = -1;
    for (int b = 0; b < bins.count; ++b) {
      std::size_t n = 0;
      for (const LaneSample& p : per_bin[static_cast<std::size_t>(b)]) {
        n += std::abs(-p.y - t.centre[static_cast<std::size_t>(b)]) < w / 3 ? 1 : 0;
      }
      if (static_cast<int>(n) < options.min_samples_per_bin / 2) continue;
      if (t.first < 0) t.first = b;
      t.last = b;
    }
    if (t.first < 0) out.erase(lanes);
  }
  return out;
}

Road BuildRoad(const std::string& location, const LocationProfile* profile,
               const LaneCentres& centres, const Bins& bins, double x_lo, double x_hi) {
  std::vector<Lane> lanes;
  for (const auto& [id, trace] : centres) {
    std::vector<double> bx, offset, width;
    for (int b = trace.first; b <= trace.last; ++b) {
      const double here = trace.centre[static_cast<std::size_t>(b)];
      // Width: mean spacing to the nearest lane centre on each side present in this bin.
      double left = std::numeric_limits<double>::infinity(), right = left;
      for (const auto& [other, ot] : centres) {
        if (other == id || b < ot.first || b > ot.last) continue;
        const double gap = ot.centre[static_cast<std::size_t>(b)] - here;
        if (gap < 0) left = std::min(left, -gap);
        if (gap > 0) right = std::min(right, gap);
      }
      double w = 3.66;
      if (!trace.width.empty()) {
        w = trace.width[static_cast<std::size_t>(b)];
      } else if (std::isfinite(left) && std::isfinite(right)) {
        w = 0.5 * (left + right);
      } else if (std::isfinite(left)) {
        w = left;
      } else if (std::isfinite(right)) {
        w = right;
      }
      bx.push_back(bins.Centre(b));
      offset.push_back(-here);
      width.push_back(std::clamp(w, 2.5, 5.5));
    }
    Lane lane;
    lane.id = id;
    lane.kind = KindOf(profile, id);
    lane.s_begin = trace.first == 0 ? x_lo : bins.x0 + trace.first * bins.width;
    lane.s_end = trace.last == bins.count - 1 ? x_hi : bins.x0 + (trace.last + 1) * bins.width;
    lane.centre_offset = PiecewiseLinear(std::move(bx), std::move(offset));
    lane.width = PiecewiseLinear(lane.centre_offset.xs(), std::move(width));
    lanes.push_back(std::move(lane));
  }
  // The reference line is the section's left edge (Local_X = 0) along +x, so s = x and d = y.
  return Road(location, Polyline::Straight({0.0, 0.0}, 0.0, std::max(x_hi, 1.0)), std::move(lanes));
}

}  // namespace

const LocationProfile* FindLocationProfile(const std::string& location) {
  // Generated traffic names its site "<site>-sim": the same lane layout, never mistaken for data.
  constexpr std::string_view kSim = "-sim";
  std::string_view site = location;
  if (site.size() > kSim.size() && site.substr(site.size() - kSim.size()) == kSim) {
    site.remove_suffix(kSim.size());
  }
  for (const LocationProfile& p : Profiles()) {
    if (p.name == site) return &p;
  }
  return nullptr;
}

Road EstimateRoad(const std::string& location, std::span<const LaneSample> samples,
                  const LaneEstimationOptions& options) {
  MPDM_CHECK_ARGUMENT(options.bin_m > 0, "bin_m", "must be positive");
  MPDM_CHECK_ARGUMENT(options.kernel_m > 0, "kernel_m", "must be positive");
  MPDM_CHECK_ARGUMENT(options.min_samples_per_bin >= 1, "min_samples_per_bin", "must be >= 1");
  if (samples.empty()) throw InputError(location + ": no samples to estimate lanes from");

  double x_lo = std::numeric_limits<double>::infinity(), x_hi = -x_lo;
  bool have_ids = false;
  std::vector<LaneSample> steady;
  for (const LaneSample& p : samples) {
    x_lo = std::min(x_lo, p.x);
    x_hi = std::max(x_hi, p.x);
    have_ids = have_ids || p.lane_id > 0;
    if (std::abs(p.v_lat) <= options.max_lateral_speed) steady.push_back(p);
  }
  x_hi = std::max(x_hi, x_lo + 1.0);
  // Too few steady samples (a file of lane changes only): use them all rather than nothing.
  if (steady.size() < samples.size() / 10) steady.assign(samples.begin(), samples.end());
  const LocationProfile* profile = FindLocationProfile(location);
  const Bins bins{x_lo, options.bin_m,
                  std::max(1, static_cast<int>(std::ceil((x_hi - x_lo) / options.bin_m)))};

  LaneCentres centres;
  if (have_ids) {
    centres = PerLaneMedians(steady, bins, options, [](const LaneSample& p) { return p.lane_id; });
  } else if (profile != nullptr) {
    centres = LanesFromDividingLines(steady, bins, profile->main_lanes, options);
  } else {
    const std::vector<double> peaks = LateralDensity(steady, options.kernel_m).Peaks();
    double spacing = 3.66;
    for (std::size_t k = 1; k < peaks.size(); ++k)
      spacing = std::min(spacing, peaks[k] - peaks[k - 1]);
    centres = PerLaneMedians(steady, bins, options, [&](const LaneSample& p) {
      const double l = -p.y;
      const auto it = std::min_element(peaks.begin(), peaks.end(), [l](double u, double v) {
        return std::abs(u - l) < std::abs(v - l);
      });
      // Between lanes: no evidence of a centre.
      return it == peaks.end() || std::abs(*it - l) > 0.35 * spacing
                 ? 0
                 : static_cast<int>(it - peaks.begin()) + 1;
    });
  }
  if (centres.empty()) throw InputError(location + ": too few samples to estimate any lane");
  for (auto& [id, lane] : centres) {
    // Main lanes run the whole section whatever the samples show.
    if (KindOf(profile, id) == LaneKind::kMain) lane.first = 0, lane.last = bins.count - 1;
  }
  return BuildRoad(location, profile, centres, bins, x_lo, x_hi);
}

}  // namespace mpdm
