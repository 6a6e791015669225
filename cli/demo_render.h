#pragma once
// The pictures of `mpdm demo`: bird's-eye scenes of a closed-loop run or of a replayed NGSIM
// recording (viz::SceneFrame with the planner's decision and the predicted behaviours), the GIF /
// PNG output that follows the ego, the timeline figure and the summary. Both demos assemble their
// frames here so that they look the same and share every drawing rule; the command file is glue.

#include <array>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "mpdm/closed_loop/closed_loop.h"
#include "mpdm/common/recording.h"
#include "mpdm/common/statistics.h"
#include "mpdm/forward_sim/world.h"
#include "mpdm/planner/planner.h"
#include "mpdm/prediction/features.h"
#include "mpdm/viz/gif_writer.h"
#include "mpdm/viz/plot.h"
#include "mpdm/viz/scene_frame.h"

namespace mpdm::cli {

// One frame under construction: the drawing plus what the drawing cannot carry (which vehicle a
// box is, where the camera goes).
struct DemoScene {
  viz::SceneFrame frame;
  std::vector<std::int64_t> ids;  // of frame.vehicles, same order
  Eigen::Vector2d focus{0, 0};    // world point the camera follows (the ego's centre)
  double focus_s = 0;             // its s on the road
  const Road* road = nullptr;     // for the camera's lateral placement; must outlive the scene

  // Appends a box (and its id).
  void Add(std::int64_t id, viz::VehicleBox box);
  // Sets the behaviour arrows of the boxes whose id has a likelihood; others keep theirs.
  void SetBehaviors(std::span<const BehaviorLikelihood> likelihoods);
};

// The lane edges of `road` over [s_from, s_to], sampled every `step` m: a lane's left edge is
// dashed where another lane lies left of it (a divider, drawn once) and solid at the road's edge;
// the right edge is drawn (solid) only where no lane lies right of it. Runs break where a lane
// starts or ends or the style changes.
std::vector<viz::LaneLine> LaneLines(const Road& road, double s_from, double s_to,
                                     double step = 2.0);

// The box of a simulated vehicle.
viz::VehicleBox BoxOf(const World::Vehicle& vehicle, viz::VehicleRole role);

// The vehicles of `world` within `half_window` m (along the road) of the ego, the ego in its role,
// and the lane lines around it.
DemoScene SceneOfWorld(const World& world, std::size_t ego, double half_window);

// The planner's side of a frame: its chosen trajectory (bold), the other candidates' (faint) and
// its predictions as arrows on the vehicles it was told about (matched by id).
void AddDecision(const Decision& decision, DemoScene& scene);

// The info panel lines: time, decision, speed, planning time, fallback flag, plus `extra` lines.
std::vector<std::string> InfoLines(double t, double speed, double desired_speed,
                                   const Decision* decision,
                                   const std::vector<std::string>& extra = {});

// A recording as the recorded demo annotates it: which track a vehicle is, and what it was about
// to do (its lane crossings). The scene itself comes from the recorded closed loop.
class RecordedReplay {
 public:
  // `recording` must outlive the replay; `crossings` as FindLaneCrossings gives them.
  RecordedReplay(const Recording& recording, std::vector<LaneCrossing> crossings);

  const Recording& recording() const { return *recording_; }
  // The ground truth to show: "LCL in 2.3 s" (or LCR) within lead_s before one of the track's
  // crossings, "LCL now" from the crossing frame for the next kNowFrames frames (long enough to be
  // seen at any GIF rate), nullopt otherwise.
  std::optional<std::string> LaneChangeTag(std::size_t track, std::int32_t frame,
                                           double lead_s = 4.0) const;
  // The track of `vehicle_id` (its longest segment); nullopt when absent.
  std::optional<std::size_t> FindTrack(std::int64_t vehicle_id) const;
  // The default ego: of the tracks with a lane crossing, the one with the most company (other
  // vehicles within 100 m, counted every second over its first window_s), then the one present
  // longest; nullopt when no track changes lanes.
  std::optional<std::size_t> DefaultEgoTrack(double window_s = 60.0) const;

  static constexpr int kNowFrames = 10;

 private:
  const Recording* recording_;
  std::vector<std::vector<std::int32_t>> crossing_frames_;  // by track, ascending
  std::vector<std::vector<bool>> crossing_left_;            // same shape
};

// Ego speed, decision and every policy's score over time, as the timeline figure.
class Timeline {
 public:
  void Add(double t, double speed, const Decision* decision);
  // Two panels: the speed (with the desired speed) carrying the decision as markers (colour =
  // lateral intent as the frames' arrows, marker = speed variant, fallbacks black), and each
  // policy's score. Scores are shown down to a robust lower bound (5th percentile) so that a few
  // collision-scored candidates do not flatten the rest.
  viz::Figure ToFigure(const std::string& title, double desired_speed) const;
  bool empty() const { return samples_.empty(); }

 private:
  struct Sample {
    double t = 0, speed = 0;
    bool decided = false;  // a decision exists (none before the first cycle)
    EgoPolicy policy;
    int target_lane = 0;
    bool fallback = false;
    std::array<double, 9> scores{};  // by AllEgoPolicies() index; NaN where not evaluated
  };
  std::vector<Sample> samples_;
};

struct DemoOutputOptions {
  std::string dir = "out/demo";
  int png_every = 50;  // steps between PNG frames (frames/frame_XXXX.png)
  int gif_every = 2;   // steps between GIF frames
  int width_px = 1200, height_px = 360;
  double window_length = 200;  // m along the road
  double px_per_m_lateral = 10;
};

// Renders the frames of a run into DIR/demo.gif and DIR/frames/. The camera follows the scene's
// focus along the road (the ego a third from the left, the road below the info panel).
class DemoWriter {
 public:
  // Creates the directories; FileError naming the path when it cannot.
  explicit DemoWriter(DemoOutputOptions options);
  ~DemoWriter();
  // Whether step `step` is drawn at all: callers build scenes only for those.
  bool Wants(long step) const;
  void Add(long step, const DemoScene& scene);
  // Finishes the GIF (FileError on a write failure).
  void Close();

  const DemoOutputOptions& options() const { return options_; }
  int gif_frames() const;
  const std::vector<std::string>& pngs() const { return pngs_; }
  double render_seconds() const { return render_seconds_; }

 private:
  DemoOutputOptions options_;
  std::unique_ptr<viz::GifWriter> gif_;
  std::vector<std::string> pngs_;
  double render_seconds_ = 0;
};

// summary.json: ToJson(metrics) plus the planning p99 and the `extra` fields.
nlohmann::json SummaryJson(const EpisodeMetrics& metrics, const nlohmann::json& extra);
// The printed summary: distance, mean speed, lane changes, min TTC, planning mean / p99,
// collisions.
void PrintSummary(const EpisodeMetrics& metrics);

}  // namespace mpdm::cli
