#include "behavior_plots.h"

#include <cstdio>
#include <filesystem>
#include <numeric>
#include <system_error>

#include "mpdm/common/error.h"

namespace mpdm::cli {
namespace {

constexpr double kBinWidth = 0.5;  // s, metrics.h's TTLC bins
const char* const kTtlcLabel = "time to lane change (s)";
const char* const kEventNames[2] = {"LCL", "LCR"};

std::vector<double> BinCentres() {
  std::vector<double> x;
  for (int b = 0; b < kTtlcBins; ++b) x.push_back(kBinWidth * (b + 0.5));
  return x;
}

viz::Range TtlcRange() { return {0, kBinWidth * kTtlcBins}; }

void RequireLaneChangeSamples(const BehaviorMetrics& m, const std::string& model_label) {
  const long n = std::accumulate(m.count_by_ttlc.begin(), m.count_by_ttlc.end(), 0L);
  if (n == 0) {
    throw InputError("plots of " + model_label +
                     ": no lane-change-event samples, nothing to plot against TTLC");
  }
}

BehaviorMetrics MetricsOf(const std::vector<PredictionRow>& rows, const std::string& label) {
  if (rows.empty()) throw InputError("plots of " + label + ": no predictions to plot");
  BehaviorMetrics m = ComputeMetrics(rows);
  RequireLaneChangeSamples(m, label);
  return m;
}

// The stacked bars of the fraction of event `e`'s samples predicted LK, LCL, LCR per TTLC bin.
viz::Axes DistributionAxes(const BehaviorMetrics& m, int e, const std::string& title) {
  viz::Axes ax{.title = title,
               .x_label = kTtlcLabel,
               .y_label = "fraction of samples predicted",
               .x_range = TtlcRange(),
               .y_range = viz::Range{0, 1},
               .bar_width = 0.85 * kBinWidth,
               .legend = viz::LegendPosition::kOutsideRight,
               .grid = false};
  for (int k = 0; k < kBehaviors; ++k) {
    viz::BarSeries s{.label = std::string("predicted ") + ToString(static_cast<Behavior>(k)),
                     .x = BinCentres(),
                     .color = {.explicit_color = viz::BehaviorColor(k)}};
    for (int b = 0; b < kTtlcBins; ++b) {
      s.height.push_back(m.distribution[static_cast<std::size_t>(e)][static_cast<std::size_t>(b)]
                                       [static_cast<std::size_t>(k)]);
    }
    ax.bars.push_back(std::move(s));
  }
  return ax;
}

std::string InDir(const std::string& dir, const char* name) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw FileError(dir, 0, "cannot create directory: " + ec.message());
  return (std::filesystem::path(dir) / name).string();
}

std::string Save(const viz::Figure& f, const std::string& dir, const char* name) {
  const std::string path = InDir(dir, name);
  f.SavePng(path);
  return path;
}

}  // namespace

viz::Figure NllByTtlcFigure(const std::vector<std::pair<std::string, BehaviorMetrics>>& models) {
  CheckArgument(!models.empty(), "models", "need at least one model");
  viz::Axes ax{.title = "NLL of lane-change-event samples by TTLC (0.5 s bins)",
               .x_label = kTtlcLabel,
               .y_label = "negative log-likelihood (nats)",
               .x_range = TtlcRange(),
               .legend = viz::LegendPosition::kTopLeft};
  for (std::size_t i = 0; i < models.size(); ++i) {
    const auto& [label, m] = models[i];
    ax.lines.push_back({.label = label,
                        .x = BinCentres(),
                        .y = {m.nll_by_ttlc.begin(), m.nll_by_ttlc.end()},
                        .color = {.palette_index = static_cast<int>(i)},
                        .marker = viz::Marker::kCircle});
  }
  // With one model, its LK-event NLL shows what "no lane change ahead" costs for comparison.
  if (models.size() == 1) {
    const double lk = models[0].second.nll_lk_events;
    ax.lines.push_back({.label = "LK-event samples (all)",
                        .x = {TtlcRange().lo, TtlcRange().hi},
                        .y = {lk, lk},
                        .color = {.explicit_color = viz::Color{120, 120, 120, 255}},
                        .line_width = 1.5,
                        .dashed = true});
  }
  return {.width = 900, .height = 520, .panels = {std::move(ax)}};
}

viz::Figure PredictionDistributionFigure(const BehaviorMetrics& m, const std::string& model_label) {
  viz::Figure f{.width = 1000,
                .height = 760,
                .title = model_label + ": prediction distribution before lane changes"};
  for (int e = 0; e < 2; ++e) {
    f.panels.push_back(DistributionAxes(m, e, std::string(kEventNames[e]) + " events"));
  }
  return f;
}

viz::Figure ReliabilityFigure(const BehaviorMetrics& m, const std::string& model_label) {
  std::vector<double> conf, acc;
  std::vector<long> counts;
  for (const BehaviorMetrics::ReliabilityBin& b : m.reliability) {
    conf.push_back(b.confidence);
    acc.push_back(b.accuracy);
    counts.push_back(b.count);
  }
  char title[160];
  std::snprintf(title, sizeof title, "%s: reliability of the arg-max (ECE %.4f)",
                model_label.c_str(), m.ece);
  return {
      .width = 640, .height = 620, .panels = {viz::ReliabilityDiagram(conf, acc, counts, title)}};
}

std::vector<std::string> WriteBehaviorPlots(const std::vector<PredictionRow>& rows,
                                            const std::string& model_label,
                                            const std::string& dir) {
  const BehaviorMetrics m = MetricsOf(rows, model_label);
  viz::Figure nll = NllByTtlcFigure({{model_label, m}});
  nll.panels[0].title = model_label + ": " + nll.panels[0].title;
  return {Save(nll, dir, "nll_vs_ttlc.png"),
          Save(PredictionDistributionFigure(m, model_label), dir, "prediction_distribution.png"),
          Save(ReliabilityFigure(m, model_label), dir, "reliability.png")};
}

std::vector<std::string> WriteComparisonPlots(
    const std::vector<std::pair<std::string, std::vector<PredictionRow>>>& models,
    const std::string& dir) {
  std::vector<std::pair<std::string, BehaviorMetrics>> metrics;
  for (const auto& [label, rows] : models) metrics.emplace_back(label, MetricsOf(rows, label));
  return WriteComparisonPlots(metrics, dir);
}

std::vector<std::string> WriteComparisonPlots(
    const std::vector<std::pair<std::string, BehaviorMetrics>>& metrics, const std::string& dir) {
  CheckArgument(!metrics.empty(), "models", "need at least one model");
  for (const auto& [label, m] : metrics) RequireLaneChangeSamples(m, label);

  const std::string& first = metrics[0].first;
  viz::Axes lcr = DistributionAxes(
      metrics[0].second, 1,
      metrics.size() > 1 ? "LCR events: " + first + " (bars) vs the other models (lines)"
                         : "LCR events: " + first);
  for (std::size_t i = 1; i < metrics.size(); ++i) {
    viz::LineSeries s{.label = metrics[i].first + ": predicted LCR",
                      .x = BinCentres(),
                      .color = {.palette_index = static_cast<int>(i) + 3},
                      .line_width = 2.5,
                      .marker = viz::Marker::kSquare};
    for (int b = 0; b < kTtlcBins; ++b)
      s.y.push_back(metrics[i].second.distribution[1][static_cast<std::size_t>(b)][2]);
    lcr.lines.push_back(std::move(s));
  }
  const viz::Figure dist{.width = 1000, .height = 460, .panels = {std::move(lcr)}};
  return {Save(NllByTtlcFigure(metrics), dir, "compare_nll_vs_ttlc.png"),
          Save(dist, dir, "compare_lcr_distribution.png")};
}

}  // namespace mpdm::cli
