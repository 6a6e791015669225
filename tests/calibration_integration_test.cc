// The calibrations on the real NGSIM pieces and highD recordings: the files parse with the
// counts their SOURCE.md documents, and the fitted populations are physically plausible.
#include <algorithm>
#include <set>

#include <gtest/gtest.h>

#include "mpdm/calibration/calibration.h"
#include "mpdm/calibration/car_following_data.h"
#include "mpdm/calibration/highd_calibration.h"
#include "mpdm/calibration/report.h"
#include "mpdm/common/ngsim.h"
#include "test_data.h"

namespace mpdm {
namespace {

struct DtwCounts {
  const char* file;
  std::size_t rows, vehicles;
  std::int64_t first_stamp, last_stamp;
};

// ../shared/data/ngsim/SOURCE.md, section C.
constexpr DtwCounts kDtw[] = {
    {"ngsim/i80_per_lane_dtw/I-80_0400pm-0415pm_lane1.csv", 104284, 378, 220, 9783},
    {"ngsim/i80_per_lane_dtw/I-80_0400pm-0415pm_lane7.csv", 29931, 207, 450, 9525},
    {"ngsim/i80_per_lane_dtw/I-80_0500pm-0515pm_lane7.csv", 54687, 218, 374, 9087},
    {"ngsim/i80_per_lane_dtw/I-80_0515pm-0530pm_lane7.csv", 69779, 219, 727, 10231},
};

TEST(CalibrationDataTest, DtwFilesParseWithTheDocumentedCounts) {
  for (const DtwCounts& c : kDtw) {
    MPDM_REQUIRE_DATA(path, c.file);
    const DtwTable t = ReadDtwFile(path);
    EXPECT_EQ(t.rows.size(), c.rows) << c.file;
    EXPECT_EQ(t.vehicles, c.vehicles) << c.file;
    std::set<std::int64_t> ids;
    std::int64_t lo = t.rows.front().time_stamp, hi = lo;
    for (const DtwRow& r : t.rows) {
      ids.insert(r.vehicle_id);
      lo = std::min(lo, r.time_stamp);
      hi = std::max(hi, r.time_stamp);
    }
    EXPECT_EQ(ids.size(), c.vehicles) << c.file;
    EXPECT_EQ(lo, c.first_stamp) << c.file;
    EXPECT_EQ(hi, c.last_stamp) << c.file;
    const std::vector<CarFollowingEpisode> episodes = DtwEpisodes(t);
    EXPECT_GT(episodes.size(), 40u) << c.file;
    for (const CarFollowingEpisode& e : episodes) {
      ASSERT_GE(e.duration_s(), 15.0);
      ASSERT_GT(e.Gap(0), 0.0);
      ASSERT_NE(e.leader_id, -1);
    }
  }
}

TEST(CalibrationDataTest, HeadwayEpisodesFromTheUs101Tracks) {
  MPDM_REQUIRE_DATA(path, "ngsim/us101_0750am-0805am_subset370veh.csv");
  const NgsimTable t = ReadNgsimFile(path);
  EXPECT_EQ(t.rows.size(), 156239u);
  const std::vector<CarFollowingEpisode> episodes = HeadwayEpisodes(t);
  EXPECT_GT(episodes.size(), 100u);
  for (const CarFollowingEpisode& e : episodes) {
    for (std::size_t i = 0; i < e.size(); ++i) {
      ASSERT_GT(e.Gap(i), 0.0);
      // A reconstructed leader is a physical vehicle: no reversing, no warp speed.
      ASSERT_GT(e.leader_v[i], -1.0);
      ASSERT_LT(e.leader_v[i], 40.0);
    }
  }
}

TEST(CalibrationDataTest, GapFeaturesHaveTheDocumentedMedians) {
  MPDM_REQUIRE_DATA(path, "ngsim_lc_gap_features_demianwang/lc_gap_features_at_action_start.csv");
  const GapFeatures g = ReadGapFeatures(path);
  EXPECT_EQ(g.lead_m.size(), 1012u);
  EXPECT_EQ(g.lag_m.size(), 1012u);
  // SOURCE.md: medians at action start 7.9 m (leader) and 13.4 m (follower).
  EXPECT_NEAR(Summarise(g.lead_m).median, 7.9, 0.05);
  EXPECT_NEAR(Summarise(g.lag_m).median, 13.4, 0.05);
  const LogNormalFit lead = FitLogNormal(g.lead_m);
  EXPECT_EQ(lead.n + lead.excluded, 1012u);
  EXPECT_NEAR(lead.Median(), 7.9, 2.0);
}

TEST(CalibrationTest, FittedPopulationIsPlausible) {
  MPDM_REQUIRE_DATA(probe, "ngsim/us101_0750am-0805am_subset370veh.csv");
  CalibrationOptions options;
  options.max_idm_episodes = 250;  // a seeded subset keeps the test short
  const CalibrationResult r =
      Calibrate(::mpdm::testing::DataDir().string(),
                LoadCalibrationSources(DefaultCalibrationSourcesFile()), {}, options);
  const IdmPopulationFit& idm = r.report.idm;
  EXPECT_EQ(idm.episodes_fitted, 250u);
  EXPECT_GT(idm.episodes_available, 800u);
  EXPECT_EQ(idm.kept + idm.not_converged + idm.rejected_error, idm.episodes_fitted);
  EXPECT_GT(idm.kept, 200u);
  EXPECT_LT(idm.rmse_gap_m.median, 2.0);
  // Medians of the identified values in the range of published IDM calibrations.
  EXPECT_GT(idm.T.median, 0.5);
  EXPECT_LT(idm.T.median, 2.5);
  EXPECT_GT(idm.s0.median, 0.5);
  EXPECT_LT(idm.s0.median, 6.0);
  EXPECT_GT(idm.a.median, 0.3);
  EXPECT_LT(idm.a.median, 3.0);
  EXPECT_GT(idm.b.median, 0.3);
  EXPECT_LT(idm.b.median, 4.0);

  const LaneChangePopulationFit& lc = r.report.lane_changes;
  EXPECT_GT(lc.accepted, 100u);
  EXPECT_GT(lc.duration_s.median, 3.0);
  EXPECT_LT(lc.duration_s.median, 8.0);
  EXPECT_GT(lc.lateral_speed_at_crossing_mps.median, 0.4);
  EXPECT_LT(lc.lateral_speed_at_crossing_mps.median, 2.0);

  EXPECT_EQ(r.report.gaps.rows, 1012u);
  EXPECT_NEAR(r.report.gaps.lead_m.median, 7.9, 0.05);
  EXPECT_NEAR(r.report.gaps.lag_m.median, 13.4, 0.05);
  // Minimum gaps are a lower tail of the accepted ones.
  EXPECT_LT(r.population.min_lead_gap_m.mean, r.report.gaps.lead_m.median);
  EXPECT_LT(r.population.min_lag_gap_m.mean, r.report.gaps.lag_m.median);

  EXPECT_EQ(r.report.noise.samples, 29800u);
  EXPECT_GT(r.population.noise_longitudinal_m, 0.0);
  EXPECT_LT(r.population.noise_longitudinal_m, 0.5);
  EXPECT_GT(r.population.noise_lateral_m, 0.0);
  EXPECT_LT(r.population.noise_lateral_m, 0.5);

  EXPECT_GT(r.real.speed_mps.size(), 200000u);
  EXPECT_FALSE(r.population.provenance.empty());
  const std::string md = CalibrationMarkdown(r, nullptr);
  EXPECT_NE(md.find("## Car following: IDM"), std::string::npos);
  EXPECT_EQ(md.find("## Validation"), std::string::npos);
}

TEST(CalibrationTest, HighDPopulationIsPlausibleAndTheHeldOutRecordingStaysOut) {
  MPDM_REQUIRE_DATA(probe, "highd/01_tracks.csv.gz");
  HighDCalibrationOptions options;
  options.idm.max_episodes = 200;  // a seeded subset keeps the test short
  options.speed_scenario_minutes = 3;
  const HighDCalibrationResult r =
      CalibrateHighD(::mpdm::testing::DataDir().string(),
                     LoadCalibrationSources(DefaultCalibrationSourcesFile()), {}, options);
  const HighDCalibrationReport& c = r.report;
  // SOURCE.md: 9,801 vehicles over the five recordings, 1,368 of them in recording 06.
  std::size_t fit_tracks = 0, validation_tracks = 0;
  for (const HighDRecordingCount& n : c.recordings) {
    (n.role == "fit" ? fit_tracks : validation_tracks) += n.tracks;
    EXPECT_NE(n.role == "fit", n.file == "highd/06_tracks.csv.gz") << n.file;
  }
  EXPECT_EQ(fit_tracks, 9801u - 1368u);
  EXPECT_EQ(validation_tracks, 1368u);
  EXPECT_GT(c.idm.kept, 150u);
  EXPECT_GT(c.idm.T.median, 0.5);
  EXPECT_LT(c.idm.T.median, 2.0);
  // German motorways: cars free at 25-40 m/s, trucks at about 80-90 km/h.
  EXPECT_GT(c.free_speed.car_mps.median, 25.0);
  EXPECT_LT(c.free_speed.car_mps.median, 40.0);
  EXPECT_GT(c.free_speed.truck_mps.median, 21.0);
  EXPECT_LT(c.free_speed.truck_mps.median, 26.0);
  EXPECT_NEAR(c.free_speed.truck_share, 0.2, 0.05);
  // Critical gaps exist and lie below the accepted ones.
  EXPECT_GT(c.critical_gaps.drivers, 400u);
  EXPECT_GT(c.critical_gaps.with_rejected, 100u);
  EXPECT_LT(c.critical_gaps.lag_median(), c.accepted_lag.Median());
  EXPECT_GT(c.critical_gaps.lag_median(), 1.0);
  EXPECT_GT(c.lane_changes.accepted, 400u);
  EXPECT_GT(c.lane_changes.duration_s.median, 3.0);
  EXPECT_LT(c.lane_changes.duration_s.median, 9.0);
  EXPECT_GT(c.wander.StationarySd(), 0.05);
  EXPECT_LT(c.wander.StationarySd(), 0.5);
  EXPECT_GT(r.validation_samples.speed_mps.size(), 100000u);
  EXPECT_NE(r.population.provenance.find("non-commercial"), std::string::npos);
  const std::string md = HighDCalibrationMarkdown(r, nullptr, nullptr);
  EXPECT_NE(md.find("non-commercial research use only"), std::string::npos);
}

}  // namespace
}  // namespace mpdm
