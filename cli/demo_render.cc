#include "demo_render.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iterator>
#include <limits>
#include <numeric>

#include <nlohmann/json.hpp>

#include "mpdm/common/error.h"
#include "mpdm/common/units.h"
#include "mpdm/forward_sim/collision.h"

namespace mpdm::cli {
namespace {

std::string Format(const char* fmt, double a, double b = 0, double c = 0) {
  char buf[128];
  std::snprintf(buf, sizeof buf, fmt, a, b, c);
  return buf;
}

std::vector<Eigen::Vector2d> Path(const std::vector<TrajectoryPoint>& trajectory) {
  std::vector<Eigen::Vector2d> out;
  out.reserve(trajectory.size());
  for (const TrajectoryPoint& p : trajectory) out.emplace_back(p.x, p.y);
  return out;
}

// Dashes are drawn from the start of each line, so lines start on a world-fixed grid of the dash
// period (3 + 9 m): otherwise the dashes would travel with the camera and the road look still.
constexpr double kDashPeriod = 12.0;

}  // namespace

void DemoScene::Add(std::int64_t id, viz::VehicleBox box) {
  ids.push_back(id);
  frame.vehicles.push_back(std::move(box));
}

void DemoScene::SetBehaviors(std::span<const BehaviorLikelihood> likelihoods) {
  std::map<std::int64_t, const BehaviorLikelihood*> by_id;
  for (const BehaviorLikelihood& b : likelihoods) by_id[b.id] = &b;
  for (std::size_t i = 0; i < ids.size(); ++i) {
    const auto it = by_id.find(ids[i]);
    if (it != by_id.end()) frame.vehicles[i].behavior = it->second->p;
  }
}

std::vector<viz::LaneLine> LaneLines(const Road& road, double s_from, double s_to, double step) {
  CheckPositive(step, "LaneLines step");
  s_from = std::floor(s_from / kDashPeriod) * kDashPeriod;
  std::vector<viz::LaneLine> out;
  for (const Lane& lane : road.lanes()) {
    for (const bool left_edge : {true, false}) {
      viz::LaneLine run;
      const auto flush = [&] {
        if (run.points.size() >= 2) out.push_back(run);
        run.points.clear();
      };
      for (double s = s_from; s <= s_to + 1e-9; s += step) {
        std::optional<viz::LineStyle> style;
        if (lane.ExistsAt(s)) {
          if (left_edge) {
            style = road.LeftOf(lane.id, s) ? viz::LineStyle::kDashed : viz::LineStyle::kSolid;
          } else if (!road.RightOf(lane.id, s)) {
            style = viz::LineStyle::kSolid;
          }
        }
        if (!style || (!run.points.empty() && *style != run.style)) flush();
        if (!style) continue;
        run.style = *style;
        const double d = left_edge ? lane.LeftEdge(s) : lane.RightEdge(s);
        run.points.push_back(road.reference().ToCartesian({s, d}));
      }
      flush();
    }
  }
  return out;
}

viz::VehicleBox BoxOf(const World::Vehicle& vehicle, viz::VehicleRole role) {
  viz::VehicleBox box;
  box.x = vehicle.state.x;
  box.y = vehicle.state.y;
  box.heading = vehicle.state.heading;
  box.length = vehicle.shape.length;
  box.width = vehicle.shape.width;
  box.role = role;
  return box;
}

DemoScene SceneOfWorld(const World& world, std::size_t ego, double half_window) {
  DemoScene scene;
  scene.road = &world.road();
  const World::Vehicle& e = world.vehicle(ego);
  scene.focus = {e.state.x, e.state.y};
  scene.focus_s = e.pose.s;
  scene.frame.lane_lines = LaneLines(world.road(), e.pose.s - half_window, e.pose.s + half_window);
  for (std::size_t i = 0; i < world.size(); ++i) {
    const World::Vehicle& v = world.vehicle(i);
    if (i == ego || std::abs(v.pose.s - e.pose.s) > half_window) continue;
    scene.Add(v.id, BoxOf(v, viz::VehicleRole::kOther));
  }
  viz::VehicleBox box = BoxOf(e, viz::VehicleRole::kEgo);
  box.label = "ego";
  scene.Add(e.id, std::move(box));
  return scene;
}

void AddDecision(const Decision& decision, DemoScene& scene) {
  scene.frame.ego_plan = Path(decision.trajectory);
  for (const PolicyEvaluation& e : decision.evaluations) {
    if (e.policy == decision.policy && !decision.fallback) continue;
    scene.frame.alternatives.push_back(Path(e.trajectory));
  }
  scene.SetBehaviors(decision.predictions);
}

std::vector<std::string> InfoLines(double t, double speed, double desired_speed,
                                   const Decision* decision,
                                   const std::vector<std::string>& extra) {
  std::vector<std::string> lines = {
      Format("t         %5.1f s", t),
      Format("speed     %5.1f m/s (%.0f km/h, desired %.0f)", speed, 3.6 * speed, desired_speed)};
  if (decision != nullptr) {
    lines.push_back("decision  " + ToString(decision->policy) + " -> lane " +
                    std::to_string(decision->target_lane));
    lines.push_back(Format("planning  %5.1f ms (prediction %.1f ms), %.0f scenarios",
                           1e3 * decision->planning_seconds, 1e3 * decision->prediction_seconds,
                           decision->scenarios_sampled));
    lines.push_back(decision->fallback ? "fallback  YES: " + decision->fallback_reason
                                       : std::string("fallback  no"));
  } else {
    lines.push_back("decision  (none yet)");
  }
  lines.insert(lines.end(), extra.begin(), extra.end());
  return lines;
}

// ---------------------------------------------------------------------------------------------

RecordedReplay::RecordedReplay(const Recording& recording, std::vector<LaneCrossing> crossings)
    : recording_(&recording),
      crossing_frames_(recording.tracks.size()),
      crossing_left_(recording.tracks.size()) {
  std::sort(crossings.begin(), crossings.end(), [](const LaneCrossing& a, const LaneCrossing& b) {
    return a.track != b.track ? a.track < b.track : a.frame < b.frame;
  });
  for (const LaneCrossing& c : crossings) {
    CheckArgument(c.track < recording.tracks.size(), "RecordedReplay crossings",
                  "track index out of range");
    crossing_frames_[c.track].push_back(c.frame);
    crossing_left_[c.track].push_back(c.left());
  }
}

std::optional<std::string> RecordedReplay::LaneChangeTag(std::size_t track, std::int32_t frame,
                                                         double lead_s) const {
  const std::vector<std::int32_t>& frames = crossing_frames_.at(track);
  const long lead = std::lround(lead_s / kFrameSeconds);
  for (std::size_t k = 0; k < frames.size(); ++k) {
    const std::string name = crossing_left_[track][k] ? "LCL" : "LCR";
    const long ahead = frames[k] - frame;
    if (ahead > 0 && ahead <= lead) {
      return name + Format(" in %.1f s", static_cast<double>(ahead) * kFrameSeconds);
    }
    if (ahead <= 0 && ahead > -kNowFrames) return name + " now";
  }
  return std::nullopt;
}

std::optional<std::size_t> RecordedReplay::FindTrack(std::int64_t vehicle_id) const {
  std::optional<std::size_t> best;
  for (std::size_t i = 0; i < recording_->tracks.size(); ++i) {
    const Track& t = recording_->tracks[i];
    if (t.vehicle_id != vehicle_id) continue;
    if (!best || t.points.size() > recording_->tracks[*best].points.size()) best = i;
  }
  return best;
}

std::optional<std::size_t> RecordedReplay::DefaultEgoTrack(double window_s) const {
  // Company: other vehicles within kCompanyRange m along the road, counted once a second over the
  // track's first window_s (a sparse recording has many lane changers driving alone).
  constexpr double kCompanyRange = 100.0;
  const long window = std::lround(window_s / kFrameSeconds);
  const long every = std::lround(1.0 / kFrameSeconds);
  std::optional<std::size_t> best;
  std::pair<long, std::size_t> best_score{-1, 0};
  for (std::size_t i = 0; i < recording_->tracks.size(); ++i) {
    if (crossing_frames_[i].empty()) continue;
    const Track& t = recording_->tracks[i];
    long company = 0;
    for (long k = 0; k < window && k < static_cast<long>(t.points.size()); k += every) {
      const TrackPoint& p = t.points[static_cast<std::size_t>(k)];
      for (std::size_t j = 0; j < recording_->tracks.size(); ++j) {
        const TrackPoint* q = j == i ? nullptr : recording_->tracks[j].At(p.frame);
        if (q != nullptr && std::abs(q->x - p.x) <= kCompanyRange) ++company;
      }
    }
    const std::pair<long, std::size_t> score{company, t.points.size()};
    if (score > best_score) {
      best = i;
      best_score = score;
    }
  }
  return best;
}

// ---------------------------------------------------------------------------------------------

void Timeline::Add(double t, double speed, const Decision* decision) {
  Sample s;
  s.t = t;
  s.speed = speed;
  s.scores.fill(std::numeric_limits<double>::quiet_NaN());
  if (decision != nullptr) {
    s.decided = true;
    s.policy = decision->policy;
    s.target_lane = decision->target_lane;
    s.fallback = decision->fallback;
    const std::vector<EgoPolicy>& all = AllEgoPolicies();
    for (const PolicyEvaluation& e : decision->evaluations) {
      const auto it = std::find(all.begin(), all.end(), e.policy);
      if (it != all.end()) s.scores[static_cast<std::size_t>(it - all.begin())] = e.score;
    }
  }
  samples_.push_back(s);
}

viz::Figure Timeline::ToFigure(const std::string& title, double desired_speed) const {
  viz::Figure fig;
  fig.title = title;
  fig.width = 1100;
  fig.height = 760;
  fig.columns = 1;
  const std::vector<EgoPolicy>& all = AllEgoPolicies();

  // Speed with the decision on it: a marker every kMarkerEvery samples in the policy's style.
  // Both panels list all policies in the same order, so that their legends (outside, right) are
  // as wide and the time axes line up; the first panel's legend is also the key of the markers.
  constexpr std::size_t kMarkerEvery = 5;
  viz::Axes speed{.title =
                      "ego speed and decision (colour: LK / LCL / LCR as the arrows; "
                      "marker: keep o, accelerate ^, decelerate [])",
                  .x_label = "",
                  .y_label = "speed (m/s)"};
  speed.legend = viz::LegendPosition::kOutsideRight;
  viz::LineSeries v{.label = "speed",
                    .color = {.explicit_color = viz::Color{120, 120, 120, 255}},
                    .line_width = 1.5};
  for (const Sample& s : samples_) {
    v.x.push_back(s.t);
    v.y.push_back(s.speed);
  }
  speed.lines.push_back(std::move(v));
  if (!samples_.empty()) {
    speed.lines.push_back({.label = "desired",
                           .x = {samples_.front().t, samples_.back().t},
                           .y = {desired_speed, desired_speed},
                           .color = {.explicit_color = viz::kBlack},
                           .line_width = 1,
                           .dashed = true});
  }
  for (const EgoPolicy& p : all) {
    viz::ScatterSeries series{
        .label = ToString(p),
        .color = {.explicit_color = viz::BehaviorColor(static_cast<int>(p.lateral))},
        .marker_size = 6};
    series.marker = p.speed == SpeedVariant::kKeep         ? viz::Marker::kCircle
                    : p.speed == SpeedVariant::kAccelerate ? viz::Marker::kTriangle
                                                           : viz::Marker::kSquare;
    for (std::size_t k = 0; k < samples_.size(); k += kMarkerEvery) {
      const Sample& s = samples_[k];
      if (s.decided && !s.fallback && s.policy == p) {
        series.x.push_back(s.t);
        series.y.push_back(s.speed);
      }
    }
    speed.scatters.push_back(std::move(series));
  }
  viz::ScatterSeries fallback{.label = "fallback",
                              .color = {.explicit_color = viz::kBlack},
                              .marker = viz::Marker::kSquare,
                              .marker_size = 8};
  for (const Sample& s : samples_) {
    if (s.decided && s.fallback) {
      fallback.x.push_back(s.t);
      fallback.y.push_back(s.speed);
    }
  }
  speed.scatters.push_back(std::move(fallback));

  viz::Axes scores{.title = "score of each policy (higher is better; the best one is chosen)",
                   .x_label = "t (s)",
                   .y_label = "score"};
  scores.legend = viz::LegendPosition::kOutsideRight;
  std::vector<double> finite;
  for (std::size_t k = 0; k < all.size(); ++k) {
    viz::LineSeries line{.label = ToString(all[k]),
                         .color = {.palette_index = static_cast<int>(k)},
                         .line_width = 1.5};
    line.dashed = all[k].lateral != LateralIntent::kKeep;
    for (const Sample& s : samples_) {
      line.x.push_back(s.t);
      line.y.push_back(s.scores[k]);
      if (std::isfinite(s.scores[k])) finite.push_back(s.scores[k]);
    }
    scores.lines.push_back(std::move(line));
  }
  if (finite.size() >= 2) {
    const double hi = *std::max_element(finite.begin(), finite.end());
    double lo = Percentile(finite, 0.05);
    if (hi - lo < 1e-3) lo = hi - 1;
    lo -= 0.1 * (hi - lo);
    scores.y_range = viz::Range{lo, hi + 0.05 * (hi - lo)};
  } else {
    scores.y_range = viz::Range{-1, 1};
  }
  if (samples_.empty()) speed.y_range = viz::Range{0, 1};
  const viz::Range x =
      samples_.empty()
          ? viz::Range{0, 1}
          : viz::Range{samples_.front().t, std::max(samples_.back().t, samples_.front().t + 1)};
  speed.x_range = x;
  scores.x_range = x;
  fig.panels = {std::move(speed), std::move(scores)};
  return fig;
}

// ---------------------------------------------------------------------------------------------

DemoWriter::DemoWriter(DemoOutputOptions options) : options_(std::move(options)) {
  CheckArgument(options_.png_every >= 1 && options_.gif_every >= 1, "DemoWriter",
                "png_every and gif_every must be at least 1");
  std::error_code ec;
  std::filesystem::create_directories(std::filesystem::path(options_.dir) / "frames", ec);
  if (ec) throw FileError(options_.dir, 0, "cannot create: " + ec.message());
  // Old frames of a longer run would read as part of this one.
  for (const auto& e :
       std::filesystem::directory_iterator(std::filesystem::path(options_.dir) / "frames", ec)) {
    if (e.path().extension() == ".png") std::filesystem::remove(e.path(), ec);
  }
  const int delay_cs = static_cast<int>(std::lround(100.0 * kFrameSeconds * options_.gif_every));
  gif_ = std::make_unique<viz::GifWriter>(options_.dir + "/demo.gif", options_.width_px,
                                          options_.height_px, delay_cs);
}

DemoWriter::~DemoWriter() = default;

bool DemoWriter::Wants(long step) const {
  return step % options_.gif_every == 0 || step % options_.png_every == 0;
}

int DemoWriter::gif_frames() const { return gif_->frames(); }

void DemoWriter::Add(long step, const DemoScene& scene) {
  if (!Wants(step)) return;
  const auto start = std::chrono::steady_clock::now();
  viz::ViewOptions view;
  view.width_px = options_.width_px;
  view.height_px = options_.height_px;
  view.window_length = options_.window_length;
  view.window_width = options_.height_px / options_.px_per_m_lateral;
  // The ego a third from the left (the plan reaches ahead); the road's left edge just below the
  // info panel, so the panel never hides a lane.
  double left_edge = scene.focus.y() + 8;
  if (scene.road != nullptr) {
    double d_left = -std::numeric_limits<double>::infinity();
    for (const Lane& lane : scene.road->lanes()) {
      if (lane.ExistsAt(scene.focus_s)) d_left = std::max(d_left, lane.LeftEdge(scene.focus_s));
    }
    if (std::isfinite(d_left)) {
      left_edge = scene.road->reference().ToCartesian({scene.focus_s, d_left}).y();
    }
  }
  const double panel_px = 15.0 * static_cast<double>(scene.frame.info.size()) + 30;
  const double top = left_edge + panel_px / options_.px_per_m_lateral;
  view.center = {scene.focus.x() + options_.window_length / 6, top - view.window_width / 2};
  const viz::Image image = viz::RenderSceneFrame(scene.frame, view);
  if (step % options_.gif_every == 0) gif_->AddFrame(image);
  if (step % options_.png_every == 0) {
    char name[32];
    std::snprintf(name, sizeof name, "frame_%04ld.png", step);
    const std::string path = options_.dir + "/frames/" + name;
    image.SavePng(path);
    pngs_.push_back(path);
  }
  render_seconds_ +=
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

void DemoWriter::Close() { gif_->Close(); }

// ---------------------------------------------------------------------------------------------

// ---------------------------------------------------------------------------------------------

nlohmann::json SummaryJson(const EpisodeMetrics& metrics, const nlohmann::json& extra) {
  nlohmann::json j = ToJson(metrics);
  j.erase("planning_ms");  // every cycle: the percentiles say it
  j["planning_ms_p99"] = Percentile(metrics.planning_ms, 0.99);
  for (const auto& [key, value] : extra.items()) j[key] = value;
  return j;
}

void PrintSummary(const EpisodeMetrics& m) {
  std::printf("distance        %8.1f m in %.1f s\n", m.distance_m, m.duration_s);
  std::printf("mean speed      %8.2f m/s (%.0f km/h)\n", m.mean_speed, 3.6 * m.mean_speed);
  std::printf("lane changes    %8d\n", m.lane_changes);
  if (std::isfinite(m.min_ttc)) {
    std::printf("min TTC         %8.2f s\n", m.min_ttc);
  } else {
    std::printf("min TTC         %8s (never closing on a leader)\n", "inf");
  }
  std::printf(
      "planning        %8.2f ms mean, %.2f ms p99, %.2f ms max (%d cycles, %d deadline "
      "hits, %d fallbacks, %d without a safe policy)\n",
      m.planning_ms_mean, Percentile(m.planning_ms, 0.99), m.planning_ms_max, m.cycles,
      m.deadline_hits, m.fallbacks, m.no_safe_policy);
  std::printf("collisions      %8d (%d at fault)\n", m.collisions, m.at_fault_collisions);
}

}  // namespace mpdm::cli
