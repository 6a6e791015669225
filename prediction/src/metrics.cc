#include "mpdm/prediction/metrics.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

#include "mpdm/common/error.h"

namespace mpdm {
namespace {

constexpr double kCriticalFnTtlc = 1.5;
constexpr double kCriticalFpTtlc = 5.5;
constexpr double kPredictionWindow = 4.0 + 1e-9;
constexpr double kFloor = 1e-12;  // probabilities are floored before logs

int TtlcBin(double ttlc) {
  return std::clamp(static_cast<int>((ttlc - 1e-9) / 0.5), 0, kTtlcBins - 1);
}

void Finish(ClassScores& c) {
  c.precision = c.tp + c.fp > 0 ? static_cast<double>(c.tp) / static_cast<double>(c.tp + c.fp) : 0;
  c.recall = c.tp + c.critical_fn > 0
                 ? static_cast<double>(c.tp) / static_cast<double>(c.tp + c.critical_fn)
                 : 0;
  c.f1 = c.precision + c.recall > 0 ? 2 * c.precision * c.recall / (c.precision + c.recall) : 0;
}

}  // namespace

Behavior PredictionRow::predicted() const {
  // Ties go to LK (the cautious reading of "no evidence of a change").
  int best = 0;
  for (int k = 1; k < kBehaviors; ++k) {
    if (p[static_cast<std::size_t>(k)] > p[static_cast<std::size_t>(best)]) best = k;
  }
  return static_cast<Behavior>(best);
}

double PredictionTime(const std::vector<double>& ttlc, const std::vector<bool>& hits) {
  MPDM_CHECK_ARGUMENT(ttlc.size() == hits.size(), "hits", "one per TTLC");
  double earliest = 0;
  int misses = 0;
  for (std::size_t k = 0; k < ttlc.size(); ++k) {
    if (hits[k]) {
      earliest = ttlc[k];
      misses = 0;
    } else if (++misses > 3) {
      break;
    }
  }
  return std::min(earliest, 4.0);
}

BehaviorMetrics ComputeMetrics(const std::vector<PredictionRow>& rows) {
  BehaviorMetrics m;
  m.samples = static_cast<long>(rows.size());
  m.nll_by_ttlc.fill(0);
  double nll_lk = 0;
  long n_lk = 0;
  std::array<std::array<std::array<long, kBehaviors>, kTtlcBins>, 2> dist{};
  std::array<std::array<long, kTtlcBins>, 2> dist_n{};
  std::array<double, 10> conf_sum{}, acc_sum{};
  std::map<std::pair<std::string, std::uint32_t>, std::vector<const PredictionRow*>> lc_events;
  std::map<std::pair<std::string, std::uint32_t>, bool> lk_events;
  for (const PredictionRow& r : rows) {
    for (const double p : r.p) {
      MPDM_CHECK_ARGUMENT(std::isfinite(p) && p >= 0, "rows",
                          "probabilities must be finite and >= 0");
    }
    const Behavior pred = r.predicted();
    const bool lc_label = r.label != Behavior::kLaneKeep;
    const bool pred_lc = pred != Behavior::kLaneKeep;
    for (int c = 0; c < 2; ++c) {
      const Behavior cls = c == 0 ? Behavior::kLeft : Behavior::kRight;
      ClassScores& s = m.per_class[static_cast<std::size_t>(c)];
      if (r.label == cls && pred == cls) ++s.tp;
      if (pred == cls && r.label != cls) ++s.fp;
      if (r.label == cls && r.ttlc < kCriticalFnTtlc && pred != cls) ++s.critical_fn;
      if (pred == cls && r.ttlc > kCriticalFpTtlc) ++s.critical_fp;
    }
    if (lc_label && r.ttlc < kCriticalFnTtlc && pred != r.label) ++m.critical_fn;
    if (pred_lc && r.ttlc > kCriticalFpTtlc) ++m.critical_fp;

    const double total = r.p[0] + r.p[1] + r.p[2];
    const double p_true =
        std::max(r.p[static_cast<std::size_t>(r.label)] / std::max(total, kFloor), kFloor);
    const double nll = -std::log(p_true);
    m.nll += nll;
    if (r.lane_change_event) {
      const int b = TtlcBin(r.ttlc);
      m.nll_by_ttlc[static_cast<std::size_t>(b)] += nll;
      ++m.count_by_ttlc[static_cast<std::size_t>(b)];
      lc_events[{r.recording, r.event_id}].push_back(&r);
      // The event's direction is the label of its samples within 4 s.
      if (lc_label) {
        const int e = r.label == Behavior::kLeft ? 0 : 1;
        ++dist[static_cast<std::size_t>(e)][static_cast<std::size_t>(b)]
              [static_cast<std::size_t>(pred)];
        ++dist_n[static_cast<std::size_t>(e)][static_cast<std::size_t>(b)];
      }
    } else {
      nll_lk += nll;
      ++n_lk;
      lk_events[{r.recording, r.event_id}] = true;
    }
    const double conf = r.p[static_cast<std::size_t>(pred)] / std::max(total, kFloor);
    const int cb = std::clamp(static_cast<int>(conf * 10), 0, 9);
    conf_sum[static_cast<std::size_t>(cb)] += conf;
    acc_sum[static_cast<std::size_t>(cb)] += pred == r.label ? 1.0 : 0.0;
    ++m.reliability[static_cast<std::size_t>(cb)].count;
  }
  // The distribution's LC-event samples beyond 4 s carry label LK, not the event's direction:
  // attribute them through the event's direction.
  for (const auto& [key, samples] : lc_events) {
    Behavior dir = Behavior::kLaneKeep;
    for (const PredictionRow* r : samples) {
      if (r->label != Behavior::kLaneKeep) dir = r->label;
    }
    if (dir == Behavior::kLaneKeep) continue;
    const int e = dir == Behavior::kLeft ? 0 : 1;
    for (const PredictionRow* r : samples) {
      if (r->label != Behavior::kLaneKeep) continue;  // counted above
      const int b = TtlcBin(r->ttlc);
      ++dist[static_cast<std::size_t>(e)][static_cast<std::size_t>(b)]
            [static_cast<std::size_t>(r->predicted())];
      ++dist_n[static_cast<std::size_t>(e)][static_cast<std::size_t>(b)];
    }
  }
  m.micro.tp = m.per_class[0].tp + m.per_class[1].tp;
  m.micro.fp = m.per_class[0].fp + m.per_class[1].fp;
  m.micro.critical_fn = m.per_class[0].critical_fn + m.per_class[1].critical_fn;
  m.micro.critical_fp = m.per_class[0].critical_fp + m.per_class[1].critical_fp;
  Finish(m.micro);
  Finish(m.per_class[0]);
  Finish(m.per_class[1]);
  m.nll = rows.empty() ? 0 : m.nll / static_cast<double>(rows.size());
  for (int b = 0; b < kTtlcBins; ++b) {
    const long n = m.count_by_ttlc[static_cast<std::size_t>(b)];
    m.nll_by_ttlc[static_cast<std::size_t>(b)] =
        n > 0 ? m.nll_by_ttlc[static_cast<std::size_t>(b)] / static_cast<double>(n) : std::nan("");
    for (int e = 0; e < 2; ++e) {
      const long dn = dist_n[static_cast<std::size_t>(e)][static_cast<std::size_t>(b)];
      for (int k = 0; k < kBehaviors; ++k) {
        m.distribution[static_cast<std::size_t>(e)][static_cast<std::size_t>(b)]
                      [static_cast<std::size_t>(k)] =
            dn > 0
                ? static_cast<double>(dist[static_cast<std::size_t>(e)][static_cast<std::size_t>(b)]
                                          [static_cast<std::size_t>(k)]) /
                      static_cast<double>(dn)
                : std::nan("");
      }
    }
  }
  m.nll_lk_events = n_lk > 0 ? nll_lk / static_cast<double>(n_lk) : std::nan("");
  m.lk_events = static_cast<long>(lk_events.size());
  // Average prediction time over LC events (those with LC-labelled samples).
  double time_sum = 0;
  for (const auto& [key, samples] : lc_events) {
    std::vector<const PredictionRow*> lc;
    for (const PredictionRow* r : samples) {
      if (r->label != Behavior::kLaneKeep && r->ttlc <= kPredictionWindow) lc.push_back(r);
    }
    if (lc.empty()) continue;
    std::sort(lc.begin(), lc.end(),
              [](const PredictionRow* a, const PredictionRow* b) { return a->ttlc < b->ttlc; });
    std::vector<double> ttlc;
    std::vector<bool> hits;
    for (const PredictionRow* r : lc) {
      ttlc.push_back(r->ttlc);
      hits.push_back(r->predicted() == r->label);
    }
    time_sum += PredictionTime(ttlc, hits);
    ++m.lc_events;
  }
  m.average_prediction_time = m.lc_events > 0 ? time_sum / static_cast<double>(m.lc_events) : 0;
  for (int b = 0; b < 10; ++b) {
    auto& bin = m.reliability[static_cast<std::size_t>(b)];
    if (bin.count == 0) continue;
    bin.confidence = conf_sum[static_cast<std::size_t>(b)] / static_cast<double>(bin.count);
    bin.accuracy = acc_sum[static_cast<std::size_t>(b)] / static_cast<double>(bin.count);
    m.ece += static_cast<double>(bin.count) / static_cast<double>(rows.size()) *
             std::abs(bin.accuracy - bin.confidence);
  }
  return m;
}

namespace {

// log softmax(log p / T), by log-sum-exp: the temperature applied to probabilities, as the
// models apply it to their logits (PredictProbabilities).
std::array<double, kBehaviors> TemperedLogProbabilities(const std::array<double, kBehaviors>& p,
                                                        double temperature) {
  std::array<double, kBehaviors> z;
  double top = -std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < z.size(); ++k) {
    z[k] = std::log(std::max(p[k], kFloor)) / temperature;
    top = std::max(top, z[k]);
  }
  double lse = 0;
  for (const double v : z) lse += std::exp(v - top);
  const double log_norm = top + std::log(lse);
  for (double& v : z) v -= log_norm;
  return z;
}

double NllAt(const std::vector<PredictionRow>& rows, double temperature) {
  double sum = 0;
  for (const PredictionRow& r : rows) {
    sum -= TemperedLogProbabilities(r.p, temperature)[static_cast<std::size_t>(r.label)];
  }
  return sum / static_cast<double>(std::max<std::size_t>(rows.size(), 1));
}

}  // namespace

double FitTemperature(const std::vector<PredictionRow>& rows) {
  if (rows.empty()) return 1.0;
  double lo = std::log(0.125), hi = std::log(8.0);
  const double g = (std::sqrt(5.0) - 1) / 2;
  double a = hi - g * (hi - lo), b = lo + g * (hi - lo);
  double fa = NllAt(rows, std::exp(a)), fb = NllAt(rows, std::exp(b));
  for (int it = 0; it < 60; ++it) {
    if (fa < fb) {
      hi = b, b = a, fb = fa;
      a = hi - g * (hi - lo);
      fa = NllAt(rows, std::exp(a));
    } else {
      lo = a, a = b, fa = fb;
      b = lo + g * (hi - lo);
      fb = NllAt(rows, std::exp(b));
    }
  }
  return std::exp(0.5 * (lo + hi));
}

void ApplyTemperature(std::vector<PredictionRow>& rows, double temperature) {
  MPDM_CHECK_ARGUMENT(temperature > 0 && std::isfinite(temperature), "temperature", "must be > 0");
  for (PredictionRow& r : rows) {
    const std::array<double, kBehaviors> log_p = TemperedLogProbabilities(r.p, temperature);
    for (std::size_t k = 0; k < log_p.size(); ++k) r.p[k] = std::exp(log_p[k]);
  }
}

void WritePredictionsCsv(const std::vector<PredictionRow>& rows, const std::string& path) {
  std::ofstream out(path);
  if (!out) throw FileError(path, 0, "cannot write");
  out << "recording,vehicle_id,frame,event_id,event_type,ttlc_s,label,p_lk,p_lcl,p_lcr\n";
  char buf[64];
  for (const PredictionRow& r : rows) {
    out << r.recording << ',' << r.vehicle_id << ',' << r.frame << ',' << r.event_id << ','
        << (r.lane_change_event ? "LC" : "LK") << ',';
    if (std::isinf(r.ttlc)) {
      out << "inf";
    } else {
      std::snprintf(buf, sizeof buf, "%.1f", r.ttlc);
      out << buf;
    }
    std::snprintf(buf, sizeof buf, ",%s,%.6f,%.6f,%.6f\n", ToString(r.label), r.p[0], r.p[1],
                  r.p[2]);
    out << buf;
  }
  if (!out) throw FileError(path, 0, "cannot write");
}

std::vector<PredictionRow> ReadPredictionsCsv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw FileError(path, 0, "cannot open");
  std::string line;
  std::getline(in, line);
  if (line.rfind("recording,vehicle_id,frame,event_id,event_type,ttlc_s,label,p_lk,p_lcl,p_lcr",
                 0) != 0) {
    throw FileError(path, 1, "not a predictions CSV (unexpected header)");
  }
  std::vector<PredictionRow> rows;
  std::size_t n = 1;
  while (std::getline(in, line)) {
    ++n;
    if (line.empty()) continue;
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
    if (f.size() != 10) throw FileError(path, n, "expected 10 fields");
    PredictionRow r;
    try {
      r.recording = f[0];
      r.vehicle_id = std::stoll(f[1]);
      r.frame = std::stoi(f[2]);
      r.event_id = static_cast<std::uint32_t>(std::stoul(f[3]));
      r.lane_change_event = f[4] == "LC";
      r.ttlc = f[5] == "inf" ? std::numeric_limits<double>::infinity() : std::stod(f[5]);
      r.label = f[6] == "LCL"   ? Behavior::kLeft
                : f[6] == "LCR" ? Behavior::kRight
                                : Behavior::kLaneKeep;
      for (int k = 0; k < kBehaviors; ++k)
        r.p[static_cast<std::size_t>(k)] = std::stod(f[7 + static_cast<std::size_t>(k)]);
    } catch (const std::exception&) {
      throw FileError(path, n, "malformed field");
    }
    if ((f[4] != "LC" && f[4] != "LK") || (f[6] != "LK" && f[6] != "LCL" && f[6] != "LCR")) {
      throw FileError(path, n, "event_type must be LC or LK and label LK, LCL or LCR");
    }
    rows.push_back(r);
  }
  return rows;
}

}  // namespace mpdm
