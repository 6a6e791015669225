#include "mpdm/calibration/validation.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <random>

#include <gtest/gtest.h>

#include "mpdm/calibration/report.h"

#include "mpdm/common/units.h"

namespace mpdm {
namespace {

// --- Kolmogorov-Smirnov ------------------------------------------------------------------------

TEST(KolmogorovSmirnovTest, HandComputedStatistics) {
  const std::vector<double> a = {1, 2, 3}, b = {4, 5, 6};
  EXPECT_DOUBLE_EQ(KolmogorovSmirnov(a, b).d, 1.0);
  EXPECT_DOUBLE_EQ(KolmogorovSmirnov(a, a).d, 0.0);
  EXPECT_DOUBLE_EQ(KolmogorovSmirnov(a, std::vector<double>{3, 1, 2}).d, 0.0);
  // F_a - F_b at 2: 2/4 - 0.
  EXPECT_DOUBLE_EQ(
      KolmogorovSmirnov(std::vector<double>{1, 2, 3, 4}, std::vector<double>{3, 4, 5, 6}).d, 0.5);
  // Ties across the samples count once: at 1: 1/4 - 0, at 2: 3/4 - 1.
  EXPECT_DOUBLE_EQ(
      KolmogorovSmirnov(std::vector<double>{1, 2, 2, 3}, std::vector<double>{2, 2, 2, 2}).d, 0.25);
  // Unequal sizes: {1,2} vs {1.5}: at 1: 1/2 - 0, at 1.5: 1/2 - 1.
  EXPECT_DOUBLE_EQ(KolmogorovSmirnov(std::vector<double>{1, 2}, std::vector<double>{1.5}).d, 0.5);
  const KsResult empty = KolmogorovSmirnov(a, std::vector<double>{});
  EXPECT_EQ(empty.d, 0.0);
  EXPECT_EQ(empty.p_value, 1.0);
  EXPECT_EQ(empty.n_a, 3u);
}

TEST(KolmogorovSmirnovTest, KolmogorovDistributionTail) {
  EXPECT_DOUBLE_EQ(KolmogorovTail(0.0), 1.0);
  // Q(1.36) by the first two terms of the series (the rest is below 1e-15); tabulated
  // Q(1.0) = 0.26999967, Q(0.5) = 0.9639452; the 5 % critical value is 1.3581.
  EXPECT_NEAR(KolmogorovTail(1.36), 2 * (std::exp(-2 * 1.36 * 1.36) - std::exp(-8 * 1.36 * 1.36)),
              1e-12);
  EXPECT_NEAR(KolmogorovTail(1.3581), 0.05, 1e-4);
  EXPECT_NEAR(KolmogorovTail(1.0), 0.26999967, 1e-6);
  EXPECT_NEAR(KolmogorovTail(0.5), 0.9639452, 1e-6);
  // The two series agree where the implementation switches.
  EXPECT_NEAR(KolmogorovTail(1.1799999), KolmogorovTail(1.18), 1e-6);
  EXPECT_LT(KolmogorovTail(3.0), 1e-7);
}

TEST(KolmogorovSmirnovTest, PValueSeparatesSameAndShiftedSamples) {
  std::mt19937_64 rng(1);
  std::normal_distribution<double> n(0, 1);
  std::vector<double> a, b, c;
  for (int i = 0; i < 2000; ++i) {
    a.push_back(n(rng));
    b.push_back(n(rng));
    c.push_back(n(rng) + 0.3);
  }
  EXPECT_GT(KolmogorovSmirnov(a, b).p_value, 0.01);
  EXPECT_LT(KolmogorovSmirnov(a, c).p_value, 1e-6);
  EXPECT_NEAR(KolmogorovSmirnov(a, c).d, 0.12, 0.04);  // 2 Phi(0.15) - 1 = 0.119
}

TEST(HistogramTest, FractionsOnCommonEdges) {
  const std::vector<double> a = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9};
  const std::vector<double> b = {0, 0, 0, 0, 9};
  const Histogram h = CompareHistogram(a, b, 4);
  ASSERT_EQ(h.edges.size(), 5u);
  ASSERT_EQ(h.fraction_a.size(), 4u);
  double sa = 0, sb = 0;
  for (int k = 0; k < 4; ++k) {
    sa += h.fraction_a[k];
    sb += h.fraction_b[k];
  }
  EXPECT_NEAR(sa, 1.0, 1e-12);
  EXPECT_NEAR(sb, 1.0, 1e-12);
  EXPECT_NEAR(h.fraction_b[0], 0.8, 1e-12);
  const std::string md = HistogramMarkdown(h, "m", "real", "generated");
  EXPECT_NE(md.find("| m | real % | generated % |"), std::string::npos) << md;
  EXPECT_NE(md.find("80.0"), std::string::npos) << md;
}

// --- Statistics of a hand-built NGSIM table ----------------------------------------------------

constexpr double kLength = 4.5;  // m
constexpr double kTau = 0.8;     // s, of the lane change
constexpr int kFrames = 300;

struct Vehicle {
  int id;
  double x0, v;  // centre at t = 0 (m), speed (m/s)
  int lane;      // starting lane (12 ft lanes, 1 leftmost)
  bool changes = false;
};

double LocalXFt(const Vehicle& v, double t) {
  const double centre = 6.0 + 12.0 * (v.lane - 1);
  if (!v.changes) return centre;
  // Lane 2 -> lane 1 (left) along a logistic centred at t = 15 s.
  return centre - 12.0 / (1.0 + std::exp(-(t - 15.0) / kTau));
}

// Three lanes of platoons at 15 m/s. Vehicle 100 changes from lane 2 to lane 1 at t = 15 s into
// the gap between vehicle 15 (ahead, 15 m/s) and vehicle 50 (behind, 15.5 m/s: the lag gap
// closes by 0.5 m per second). Preceding, Following, headways and Lane_ID as the generator writes
// them.
NgsimTable LaneChangeTable() {
  std::vector<Vehicle> vehicles;
  for (int k = 5; k < 10; ++k) vehicles.push_back({10 + k, 30.0 * k, 15.0, 1});
  vehicles.push_back({50, 105.0, 15.5, 1});
  for (int k = 0; k < 10; ++k) vehicles.push_back({20 + k, 30.0 * k, 15.0, 2});
  vehicles.push_back({100, 132.0, 15.0, 2, true});
  for (int k = 0; k < 10; ++k) vehicles.push_back({30 + k, 30.0 * k + 10.0, 15.0, 3});

  NgsimTable t;
  t.source = "hand-built.csv";
  t.locations = {"test-site"};
  for (NgsimColumn c :
       {NgsimColumn::kVehicleId, NgsimColumn::kFrameId, NgsimColumn::kLocalX, NgsimColumn::kLocalY,
        NgsimColumn::kLength, NgsimColumn::kWidth, NgsimColumn::kVelocity, NgsimColumn::kLaneId,
        NgsimColumn::kPreceding, NgsimColumn::kFollowing, NgsimColumn::kSpaceHeadway,
        NgsimColumn::kTimeHeadway, NgsimColumn::kLocation}) {
    t.present[static_cast<int>(c)] = true;
  }
  for (int f = 0; f < kFrames; ++f) {
    const double time = f * 0.1;
    std::vector<NgsimRow> rows;
    for (const Vehicle& v : vehicles) {
      NgsimRow r;
      r.vehicle_id = v.id;
      r.frame_id = 1 + f;
      r.local_x = LocalXFt(v, time);
      r.local_y = (v.x0 + v.v * time + 0.5 * kLength) / kFeetToMeters;
      r.length = kLength / kFeetToMeters;
      r.width = 1.8 / kFeetToMeters;
      r.velocity = v.v / kFeetToMeters;
      r.lane_id = static_cast<int>(std::floor(r.local_x / 12.0)) + 1;
      rows.push_back(r);
    }
    for (NgsimRow& r : rows) {
      double ahead = 1e300, behind = 1e300;
      for (const NgsimRow& o : rows) {
        if (o.lane_id != r.lane_id || o.vehicle_id == r.vehicle_id) continue;
        const double d = o.local_y - r.local_y;
        if (d > 0 && d < ahead) {
          ahead = d;
          r.preceding = o.vehicle_id;
        } else if (d < 0 && -d < behind) {
          behind = -d;
          r.following = o.vehicle_id;
        }
      }
      r.space_headway = r.preceding != 0 ? ahead : 0.0;
      r.time_headway = r.preceding != 0 ? ahead / r.velocity : 9999.99;
      t.rows.push_back(r);
    }
  }
  return t;
}

TEST(TrafficSamplesTest, StatisticsOfAHandBuiltTable) {
  const NgsimTable table = LaneChangeTable();
  const TrafficSamples s = TrafficSamplesFromTable(table);
  EXPECT_EQ(s.description, "hand-built.csv");
  ASSERT_EQ(s.speed_mps.size(), table.rows.size());
  EXPECT_NEAR(*std::min_element(s.speed_mps.begin(), s.speed_mps.end()), 15.0, 1e-9);
  // Platoons 30 m apart at 15 m/s: 2 s headways dominate.
  EXPECT_NEAR(Summarise(s.time_headway_s).median, 2.0, 1e-6);
  EXPECT_EQ(s.lane_changes, 1u);
  // 26 vehicles at 15 m/s and one at 15.5 m/s for 29.9 s.
  EXPECT_NEAR(s.vehicle_km, (26 * 15.0 + 15.5) * 29.9 / 1000.0, 0.01);
  EXPECT_NEAR(s.LaneChangesPerVehicleKm(), 1.0 / s.vehicle_km, 1e-12);

  ASSERT_EQ(s.lane_change_duration_s.size(), 1u);
  EXPECT_NEAR(s.lane_change_duration_s[0], 2 * kTau * std::log(19.0), 0.1);
  const double dy = 12.0 * kFeetToMeters;
  ASSERT_EQ(s.lateral_speed_at_crossing_mps.size(), 1u);
  EXPECT_NEAR(s.lateral_speed_at_crossing_mps[0], dy / (4 * kTau), 0.05);

  // Action start: the lateral speed dy/tau s(1-s) first exceeds 0.1 m/s at
  // t = 15 + tau ln(s / (1 - s)), s the root of s(1-s) = 0.1 tau / dy.
  const double c = 0.1 * kTau / dy;
  const double s_start = 0.5 - std::sqrt(0.25 - c);
  const double t_start = 15.0 + kTau * std::log(s_start / (1 - s_start));
  ASSERT_EQ(s.accepted_lead_gap_m.size(), 1u);
  ASSERT_EQ(s.accepted_lag_gap_m.size(), 1u);
  // Leader 15 at 150 + 15 t, ego at 132 + 15 t: (150 - 2.25) - (132 + 2.25).
  EXPECT_NEAR(s.accepted_lead_gap_m[0], 13.5, 0.05);
  // Follower 50 at 105 + 15.5 t: (132 + 15 t - 2.25) - (105 + 15.5 t + 2.25) = 22.5 - t / 2.
  EXPECT_NEAR(s.accepted_lag_gap_m[0], 22.5 - 0.5 * t_start, 0.15);
}

TEST(TrafficSamplesTest, NeighboursFromGeometryWithoutPrecedingAndFollowing) {
  NgsimTable table = LaneChangeTable();
  for (NgsimColumn c : {NgsimColumn::kPreceding, NgsimColumn::kFollowing,
                        NgsimColumn::kSpaceHeadway, NgsimColumn::kTimeHeadway}) {
    table.present[static_cast<int>(c)] = false;
  }
  const TrafficSamples s = TrafficSamplesFromTable(table);
  ASSERT_EQ(s.accepted_lead_gap_m.size(), 1u);
  EXPECT_NEAR(s.accepted_lead_gap_m[0], 13.5, 0.05);
  EXPECT_TRUE(s.time_headway_s.empty());
}

TEST(ValidateTest, IdenticalSamplesHaveZeroDistance) {
  const TrafficSamples s = TrafficSamplesFromTable(LaneChangeTable());
  const ValidationResult v = Validate(s, s);
  ASSERT_EQ(v.statistics.size(), 6u);
  for (const ComparedStatistic& c : v.statistics) {
    EXPECT_EQ(c.ks.d, 0.0) << c.name;
    EXPECT_EQ(c.real.n, c.generated.n) << c.name;
  }
  EXPECT_EQ(v.real_lane_changes, 1u);
  EXPECT_DOUBLE_EQ(v.real_lane_changes_per_vehicle_km, v.generated_lane_changes_per_vehicle_km);
  const std::string md = ValidationMarkdown(v);
  EXPECT_EQ(md.rfind("## Validation", 0), 0u);
  EXPECT_NE(md.find("accepted lag gap"), std::string::npos);
  EXPECT_NE(md.find("lane changes per vehicle-km"), std::string::npos);
}

TEST(ValidateTest, ShiftedSpeedsAreFarApart) {
  TrafficSamples real, generated;
  for (int i = 0; i < 100; ++i) {
    real.speed_mps.push_back(10.0 + 0.01 * i);
    generated.speed_mps.push_back(20.0 + 0.01 * i);
  }
  const ValidationResult v = Validate(real, generated);
  EXPECT_EQ(v.statistics[0].name, "speed");
  EXPECT_DOUBLE_EQ(v.statistics[0].ks.d, 1.0);
  EXPECT_NEAR(v.statistics[0].real.median, 10.495, 1e-9);
  EXPECT_EQ(v.statistics[1].ks.d, 0.0);  // both empty
}

}  // namespace
}  // namespace mpdm
