#include "mpdm/prediction/metrics.h"

#include <cmath>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "mpdm/common/error.h"

namespace mpdm {
namespace {

PredictionRow Row(std::uint32_t event, bool lc, double ttlc, Behavior label, double lk, double l,
                  double r) {
  PredictionRow row;
  row.recording = "rec";
  row.vehicle_id = event;
  row.event_id = event;
  row.lane_change_event = lc;
  row.ttlc = ttlc;
  row.label = label;
  row.p = {lk, l, r};
  return row;
}

constexpr double kInf = std::numeric_limits<double>::infinity();

// Seven samples whose every count is worked out by hand in the comments.
std::vector<PredictionRow> HandTable() {
  return {
      Row(1, true, 1.0, Behavior::kLeft, 0.2, 0.7, 0.1),      // TP left
      Row(1, true, 1.2, Behavior::kLeft, 0.6, 0.3, 0.1),      // critical FN left
      Row(1, true, 2.0, Behavior::kLeft, 0.1, 0.1, 0.8),      // FP right (not critical FN)
      Row(1, true, 6.0, Behavior::kLaneKeep, 0.3, 0.6, 0.1),  // FP left, critical FP
      Row(2, false, kInf, Behavior::kLaneKeep, 0.9, 0.05, 0.05),
      Row(2, false, kInf, Behavior::kLaneKeep, 0.2, 0.1, 0.7),  // FP right, critical FP
      Row(3, true, 0.5, Behavior::kRight, 0.1, 0.2, 0.7),       // TP right
  };
}

TEST(MetricsTest, CountsAndScoresOfAHandMadeTable) {
  const BehaviorMetrics m = ComputeMetrics(HandTable());
  const ClassScores& l = m.per_class[0];
  const ClassScores& r = m.per_class[1];
  EXPECT_EQ(l.tp, 1);
  EXPECT_EQ(l.fp, 1);
  EXPECT_EQ(l.critical_fn, 1);
  EXPECT_DOUBLE_EQ(l.precision, 0.5);
  EXPECT_DOUBLE_EQ(l.recall, 0.5);
  EXPECT_DOUBLE_EQ(l.f1, 0.5);
  EXPECT_EQ(r.tp, 1);
  EXPECT_EQ(r.fp, 2);
  EXPECT_EQ(r.critical_fn, 0);
  EXPECT_DOUBLE_EQ(r.precision, 1.0 / 3);
  EXPECT_DOUBLE_EQ(r.recall, 1.0);
  EXPECT_DOUBLE_EQ(r.f1, 0.5);
  EXPECT_DOUBLE_EQ(m.micro.precision, 0.4);
  EXPECT_DOUBLE_EQ(m.micro.recall, 2.0 / 3);
  EXPECT_NEAR(m.micro.f1, 0.5, 1e-12);
  EXPECT_EQ(m.critical_fn, 1);
  EXPECT_EQ(m.critical_fp, 2);
  const double nll = -(std::log(0.7) + std::log(0.3) + std::log(0.1) + std::log(0.3) +
                       std::log(0.9) + std::log(0.2) + std::log(0.7)) /
                     7;
  EXPECT_NEAR(m.nll, nll, 1e-9);
  EXPECT_NEAR(m.nll_by_ttlc[1], -std::log(0.7), 1e-9);  // TTLC 1.0 is in (0.5, 1.0]
  EXPECT_NEAR(m.nll_by_ttlc[0], -std::log(0.7), 1e-9);  // TTLC 0.5 is in (0, 0.5]
  EXPECT_NEAR(m.nll_lk_events, -(std::log(0.9) + std::log(0.2)) / 2, 1e-9);
  EXPECT_TRUE(std::isnan(m.nll_by_ttlc[15]));
  // Event 1 walks 1.0 (hit), 1.2, 2.0 (misses): 1.0 s; event 3: 0.5 s.
  EXPECT_EQ(m.lc_events, 2);
  EXPECT_EQ(m.lk_events, 1);
  EXPECT_NEAR(m.average_prediction_time, 0.75, 1e-12);
  // Distribution of the LCL event: TTLC 6.0 (bin 11) predicted LCL, 1.2 (bin 2) predicted LK.
  EXPECT_DOUBLE_EQ(m.distribution[0][11][1], 1.0);
  EXPECT_DOUBLE_EQ(m.distribution[0][2][0], 1.0);
  EXPECT_DOUBLE_EQ(m.distribution[1][0][2], 1.0);
  // Calibration bins 6 (2 wrong at 0.6), 7 (2 of 3 right at 0.7), 8 (wrong at 0.8), 9 (right
  // at 0.9): ECE = (2 * 0.6 + 3 * (0.7 - 2/3) + 0.8 + 0.1) / 7.
  EXPECT_NEAR(m.ece, (1.2 + 0.1 + 0.8 + 0.1) / 7, 1e-9);
  EXPECT_EQ(m.reliability[7].count, 3);
}

TEST(MetricsTest, PredictionTimeWalkToleratesThreeMissesNotFour) {
  const std::vector<double> t = {0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7};
  // A gap of exactly three misses: the walk reaches the hit at 0.5.
  EXPECT_DOUBLE_EQ(PredictionTime(t, {true, false, false, false, true, false, false}), 0.5);
  // A gap of four: the walk ends before 0.6.
  EXPECT_DOUBLE_EQ(PredictionTime(t, {true, false, false, false, false, true, true}), 0.1);
  // No hit among the last four samples: 0.
  EXPECT_DOUBLE_EQ(PredictionTime(t, {false, false, false, false, true, true, true}), 0.0);
  // Three misses first, then a hit.
  EXPECT_DOUBLE_EQ(PredictionTime(t, {false, false, false, true, false, false, false}), 0.4);
  EXPECT_DOUBLE_EQ(PredictionTime({}, {}), 0.0);
}

TEST(MetricsTest, TemperatureFitRecoversTheAnalyticOptimum) {
  // Every row says (0.9, 0.05, 0.05) while the labels are 70 % LK, 15 % LCL, 15 % LCR: the NLL is
  // least where the tempered P(LK) is 0.7, i.e. 18^a = 14/3 with a = 1/T.
  std::vector<PredictionRow> rows;
  for (int i = 0; i < 20; ++i) {
    const Behavior label = i < 14   ? Behavior::kLaneKeep
                           : i < 17 ? Behavior::kLeft
                                    : Behavior::kRight;
    rows.push_back(Row(static_cast<std::uint32_t>(i), false, kInf, label, 0.9, 0.05, 0.05));
  }
  const double expected = std::log(18.0) / std::log(14.0 / 3.0);
  EXPECT_NEAR(FitTemperature(rows), expected, 1e-4);
  ApplyTemperature(rows, expected);
  EXPECT_NEAR(rows[0].p[0], 0.7, 1e-9);
}

TEST(MetricsTest, PredictionsCsvRoundTripAndErrors) {
  const std::string path =
      (std::filesystem::temp_directory_path() / "mpdm_predictions_test.csv").string();
  const std::vector<PredictionRow> rows = HandTable();
  WritePredictionsCsv(rows, path);
  const std::vector<PredictionRow> back = ReadPredictionsCsv(path);
  ASSERT_EQ(back.size(), rows.size());
  EXPECT_TRUE(std::isinf(back[4].ttlc));
  EXPECT_EQ(back[6].label, Behavior::kRight);
  EXPECT_NEAR(back[0].p[1], 0.7, 1e-6);
  EXPECT_FALSE(back[4].lane_change_event);
  {
    std::ofstream bad(path);
    bad << "recording,vehicle_id,frame,event_id,event_type,ttlc_s,label,p_lk,p_lcl,p_lcr\n"
        << "rec,1,2,3,LC,0.5,LCX,0.1,0.2,0.7\n";
  }
  try {
    ReadPredictionsCsv(path);
    FAIL() << "accepted a bad label";
  } catch (const FileError& e) {
    EXPECT_EQ(e.line(), 2u);
  }
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace mpdm
