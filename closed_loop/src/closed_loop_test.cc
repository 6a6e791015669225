#include "mpdm/closed_loop/closed_loop.h"

#include <cmath>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "mpdm/common/error.h"

namespace mpdm {
namespace {

EpisodeMetrics Episode(double duration, double distance, int changes, double jerk,
                       std::vector<double> planning) {
  EpisodeMetrics m;
  m.scenario = "us101-dense";
  m.ego = "mpdm-cv";
  m.duration_s = duration;
  m.distance_m = distance;
  m.mean_speed = distance / duration;
  m.lane_changes = changes;
  m.rms_jerk = jerk;
  m.min_ttc = 4.0;
  m.planning_ms = std::move(planning);
  m.cycles = static_cast<int>(m.planning_ms.size());
  return m;
}

TEST(ClosedLoopSummaryTest, AggregatesByTimeAndDistance) {
  const ClosedLoopSummary s =
      Summarize({Episode(60, 1200, 2, 1.0, {1, 2, 3}), Episode(30, 900, 1, 2.0, {4})});
  EXPECT_EQ(s.episodes, 2);
  EXPECT_NEAR(s.mean_speed, 2100.0 / 90.0, 1e-12);  // total distance over total time
  EXPECT_NEAR(s.lane_changes_per_min, 3.0 / 1.5, 1e-12);
  // RMS over all steps: (600 * 1 + 300 * 4) / 900.
  EXPECT_NEAR(s.rms_jerk, std::sqrt(1800.0 / 900.0), 1e-12);
  EXPECT_NEAR(s.planning_ms_mean, 2.5, 1e-12);
  EXPECT_NEAR(s.planning_ms_p99, 3.0 + 0.97 * 1.0, 1e-12);  // interpolated between 3 and 4
  EXPECT_EQ(s.cycles, 4);
  EXPECT_EQ(s.scenario, "us101-dense");
}

TEST(ClosedLoopSummaryTest, EpisodeJsonRoundTripsForShardMerging) {
  EpisodeMetrics m = Episode(60, 1500, 3, 0.7, {2.5, 3.5});
  m.min_ttc = std::numeric_limits<double>::infinity();
  m.collisions = 1;
  const EpisodeMetrics back = EpisodeMetricsFromJson(ToJson(m));
  EXPECT_EQ(ToJson(back), ToJson(m));
  EXPECT_TRUE(std::isinf(back.min_ttc));
  EXPECT_THROW(EpisodeMetricsFromJson(nlohmann::json{{"ego", "x"}}), InputError);
}

TEST(ClosedLoopTest, ShortEpisodesRunAndReplanEveryTenthOfASecond) {
  ClosedLoopOptions o;
  o.scenario = "us101-free";
  o.episode_seconds = 5.0;
  o.warmup_seconds = 40.0;
  o.predictor = "cv";
  o.planner.max_scenarios = 4;
  int frames = 0;
  const EpisodeMetrics m = RunEpisode(o, 0, [&](const ClosedLoopFrame& f) {
    ++frames;
    ASSERT_NE(f.decision, nullptr);
    EXPECT_EQ(f.decision->trajectory.size(), 20u);
  });
  EXPECT_NEAR(m.duration_s, 5.0, 1e-9);
  EXPECT_EQ(frames, 50);
  EXPECT_EQ(m.cycles, 50);
  EXPECT_GT(m.distance_m, 5.0 * 10.0);  // free flow: well above 10 m/s
  EXPECT_EQ(m.collisions, 0);
  EXPECT_EQ(m.traffic_seed, 1000u);

  // The rule-based ego runs the same traffic seed deterministically and plans nothing.
  o.ego = "rule";
  const EpisodeMetrics a = RunEpisode(o, 0);
  const EpisodeMetrics b = RunEpisode(o, 0);
  EXPECT_EQ(a.ego_id, m.ego_id);  // the same vehicle took over
  EXPECT_EQ(a.cycles, 0);
  EXPECT_EQ(ToJson(a), ToJson(b));
}

TEST(ClosedLoopTest, RefusesBadOptionsByName) {
  ClosedLoopOptions o;
  o.ego = "magic";
  EXPECT_THROW(Validate(o), std::invalid_argument);
  o = {};
  o.scenario = "nowhere";
  EXPECT_THROW(Validate(o), InputError);
  o = {};
  o.episode_seconds = -1;
  EXPECT_THROW(Validate(o), std::invalid_argument);
}

}  // namespace
}  // namespace mpdm
