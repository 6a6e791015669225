#include "mpdm/calibration/recorded_traffic.h"

#include <cmath>
#include <functional>
#include <numbers>

#include <gtest/gtest.h>

namespace mpdm {
namespace {

// A hand-built recording on a straight two-lane road (lane 1 left of lane 2), 10 Hz, 20 s. Each
// vehicle's centre follows x(t), y(t) given in closed form; lanes come from the road.
class SceneBuilder {
 public:
  static SyntheticRoadSpec Spec() {
    SyntheticRoadSpec spec;
    spec.main_lanes = 2;
    spec.lane_width = 3.5;
    spec.length = 600.0;
    return spec;
  }
  SceneBuilder() : road_(Road::FromSpec(Spec())) {}

  double Centre(int lane) const { return road_.lane(lane).centre_offset(0.0); }

  void Add(std::int64_t id, double length, double t0, double t1,
           const std::function<double(double)>& x, const std::function<double(double)>& y,
           int vehicle_class = 2) {
    Track t;
    t.vehicle_id = id;
    t.length = length;
    t.width = 1.8;
    t.vehicle_class = vehicle_class;
    const double h = 1e-4;
    for (int k = static_cast<int>(std::lround(t0 * 10)); k <= std::lround(t1 * 10); ++k) {
      const double s = 0.1 * k;
      TrackPoint p;
      p.frame = k + 1;
      p.x = x(s);
      p.y = y(s);
      p.vx = (x(s + h) - x(s - h)) / (2 * h);
      p.vy = (y(s + h) - y(s - h)) / (2 * h);
      p.lane_id = road_.LaneAt(p.x, p.y).value_or(0);
      t.points.push_back(p);
    }
    tracks_.push_back(t);
  }

  Recording Build(double source_rate = 10.0) const {
    Recording r;
    r.road = road_;
    r.tracks = tracks_;
    r.source_frame_rate = source_rate;
    r.first_frame = 1;
    r.last_frame = 201;
    return r;
  }

 private:
  Road road_;
  std::vector<Track> tracks_;
};

const auto Constant = [](double v) { return [v](double) { return v; }; };
const auto Moving = [](double x0, double v) { return [x0, v](double t) { return x0 + v * t; }; };

// A lane change from lane 2 to lane 1 between t = 6 s and t = 9 s (cosine profile).
std::function<double(double)> ChangeToLane1(const SceneBuilder& b) {
  const double y2 = b.Centre(2), y1 = b.Centre(1);
  return [=](double t) {
    if (t <= 6) return y2;
    if (t >= 9) return y1;
    return y2 + (y1 - y2) * 0.5 * (1 - std::cos(std::numbers::pi * (t - 6) / 3));
  };
}

TEST(TrafficIndexTest, FindsTheNearestVehicleAheadAndBehindInALane) {
  SceneBuilder b;
  b.Add(1, 4.0, 0, 20, Moving(10, 20), Constant(b.Centre(1)));
  b.Add(2, 5.0, 0, 20, Moving(40, 20), Constant(b.Centre(1)));
  b.Add(3, 4.0, 0, 20, Moving(90, 20), Constant(b.Centre(1)));
  b.Add(4, 4.0, 0, 20, Moving(30, 20), Constant(b.Centre(2)));
  const Recording rec = b.Build();
  const TrafficIndex index(rec);
  EXPECT_EQ(index.At(11).size(), 4u);
  EXPECT_TRUE(index.At(0).empty());
  EXPECT_TRUE(index.At(202).empty());
  const auto ahead = index.Ahead(11, 1, 30.0, 0);  // t = 1 s: vehicles at 30, 60, 110
  ASSERT_TRUE(ahead);
  EXPECT_EQ(rec.tracks[ahead->track].vehicle_id, 2);
  const auto behind = index.Behind(11, 1, 60.0, 1);
  ASSERT_TRUE(behind);
  EXPECT_EQ(rec.tracks[behind->track].vehicle_id, 1);
  EXPECT_FALSE(index.Ahead(11, 1, 110.0, 2));
  EXPECT_FALSE(index.Behind(11, 2, 50.0, 3));  // lane 2's only vehicle is ahead of 50
  // Bumper gap: 60 - 2.5 - (30 + 2).
  EXPECT_NEAR(index.BumperGap(*behind, *index.Ahead(11, 1, 31.0, 0)), 25.5, 1e-9);
}

TEST(FollowingEpisodesTest, TheRealLeaderWithItsLengthUntilItLeaves) {
  SceneBuilder b;
  b.Add(1, 4.0, 0, 20, Moving(10, 20), Constant(b.Centre(1)));
  b.Add(2, 5.0, 0, 12, Moving(40, 20), Constant(b.Centre(1)));  // leaves after 12 s
  b.Add(3, 4.0, 0, 5, Moving(200, 20), Constant(b.Centre(2)));  // too short to follow anyone
  const Recording rec = b.Build();
  const std::vector<CarFollowingEpisode> e = FollowingEpisodes(TrafficIndex(rec));
  ASSERT_EQ(e.size(), 1u);
  EXPECT_EQ(e[0].follower_id, 1);
  EXPECT_EQ(e[0].leader_id, 2);
  EXPECT_EQ(e[0].size(), 121u);
  EXPECT_DOUBLE_EQ(e[0].leader_length_m, 5.0);
  for (std::size_t i = 0; i < e[0].size(); ++i) {
    EXPECT_NEAR(e[0].Gap(i), 40 - 10 - 2.5 - 2.0, 1e-9);
    EXPECT_NEAR(e[0].follower_v[i], 20.0, 1e-6);
  }
  // A leader beyond max_gap_m is not followed.
  EXPECT_TRUE(FollowingEpisodes(TrafficIndex(rec), {.max_gap_m = 20.0}).empty());
}

// The lane changer (id 9, 25 m/s in lane 2) overtakes lane 1's 20 m/s vehicles B, C, D and moves
// in between C and D from t = 6 s.
Recording GapScene() {
  SceneBuilder b;
  b.Add(9, 4.0, 0, 20, Moving(100, 25), ChangeToLane1(b));
  b.Add(2, 4.0, 0, 20, Moving(60, 20), Constant(b.Centre(1)));   // B
  b.Add(3, 4.0, 0, 20, Moving(110, 20), Constant(b.Centre(1)));  // C
  b.Add(4, 4.0, 0, 20, Moving(170, 20), Constant(b.Centre(1)));  // D
  return b.Build();
}

TEST(GapObservationsTest, AcceptedGapAtTheActionStartAndThePassedGapsAsRejected) {
  const Recording rec = GapScene();
  const std::vector<LaneCrossing> crossings = FindLaneCrossings(rec);
  ASSERT_EQ(crossings.size(), 1u);
  EXPECT_EQ(crossings[0].to_lane, 1);
  // The action starts at the first frame moving left faster than 0.1 m/s: just after t = 6 s.
  const std::int32_t start = ActionStart(rec, crossings[0]);
  EXPECT_EQ(start, 62);  // t = 6.1 s
  GapObservationOptions options;
  options.at_crossing = false;
  const std::vector<GapObservation> obs = GapObservations(TrafficIndex(rec), crossings, options);
  ASSERT_EQ(obs.size(), 1u);
  const double ts = 0.1 * (start - 1);
  EXPECT_NEAR(obs[0].accepted.lead_m, (170 + 20 * ts - 2) - (100 + 25 * ts + 2), 1e-9);
  EXPECT_NEAR(obs[0].accepted.lag_m, (100 + 25 * ts - 2) - (110 + 20 * ts + 2), 1e-9);
  // Search window t in [1.1, 6.1): behind C until the centres pass after t = 2 s (pair C/B; level
  // at t = 2 s, C alongside is still the lead), then the accepted pair D/C. The gap between B and
  // C is rejected at each of its frames.
  ASSERT_EQ(obs[0].rejected.size(), 10u);  // t = 1.1 .. 2.0
  for (std::size_t k = 0; k < obs[0].rejected.size(); ++k) {
    const double t = 1.1 + 0.1 * static_cast<double>(k);
    EXPECT_NEAR(obs[0].rejected[k].lead_m, (110 + 20 * t - 2) - (100 + 25 * t + 2), 1e-6);
    EXPECT_NEAR(obs[0].rejected[k].lag_m, (100 + 25 * t - 2) - (60 + 20 * t + 2), 1e-6);
  }
}

TEST(GapObservationsTest, ByDefaultTheGapIsTakenAtTheCrossing) {
  const Recording rec = GapScene();
  const std::vector<LaneCrossing> crossings = FindLaneCrossings(rec);
  ASSERT_EQ(crossings.size(), 1u);
  const double tc = 0.1 * (crossings[0].frame - 1);
  EXPECT_NEAR(tc, 7.5, 0.11);  // the centre is on the dividing line halfway through the change
  GapObservationOptions options;
  options.search_window_s = 7.0;
  const std::vector<GapObservation> obs = GapObservations(TrafficIndex(rec), crossings, options);
  ASSERT_EQ(obs.size(), 1u);
  EXPECT_NEAR(obs[0].accepted.lead_m, (170 + 20 * tc - 2) - (100 + 25 * tc + 2), 1e-9);
  EXPECT_NEAR(obs[0].accepted.lag_m, (100 + 25 * tc - 2) - (110 + 20 * tc + 2), 1e-9);
  // The window [tc - 7, tc) holds the C/B gap up to t = 2 s.
  const auto from = static_cast<std::size_t>(std::lround((tc - 7.0) * 10));
  EXPECT_EQ(obs[0].rejected.size(), 20u - from + 1u);
  // The default 5 s window starts after the C/B gap has passed.
  EXPECT_TRUE(GapObservations(TrafficIndex(rec), crossings)[0].rejected.empty());
}

TEST(GapObservationsTest, AnEmptyTargetLaneOffersInfiniteGaps) {
  SceneBuilder b;
  b.Add(9, 4.0, 0, 20, Moving(100, 25), ChangeToLane1(b));
  const Recording rec = b.Build();
  const std::vector<GapObservation> obs =
      GapObservations(TrafficIndex(rec), FindLaneCrossings(rec));
  ASSERT_EQ(obs.size(), 1u);
  EXPECT_TRUE(std::isinf(obs[0].accepted.lead_m));
  EXPECT_TRUE(std::isinf(obs[0].accepted.lag_m));
  EXPECT_TRUE(obs[0].rejected.empty());
}

TEST(LaneChoiceObservationsTest, OneDecisionPerSecondWithMobilGainsAndTheChangeInItsInterval) {
  SceneBuilder b;                                                // the section runs 0-600 m
  b.Add(1, 5.0, 0, 20, Moving(100, 25), ChangeToLane1(b));       // A, lane 2 -> 1 at 6-9 s
  b.Add(2, 5.0, 0, 20, Moving(150, 25), Constant(b.Centre(2)));  // B, A's leader, 45 m gap
  b.Add(3, 5.0, 0, 20, Moving(300, 30), Constant(b.Centre(1)));  // C, faster, lane 1
  const Recording rec = b.Build();
  const TrafficIndex index(rec);
  const std::vector<LaneCrossing> crossings = FindLaneCrossings(rec);
  ASSERT_EQ(crossings.size(), 1u);
  LaneChoiceOptions options;
  const std::vector<LaneChoiceObservation> obs =
      LaneChoiceObservations(index, crossings, options, /*group=*/7);
  // Seen 80 m beyond both ends: A at t = 0..16 s, B 0..14 s, C 0..7 s. A's action starts at
  // 6.1 s (t = 6 s decides it); 7..12 s lie between that start and 5 s after its crossing
  // (7.5 s).
  EXPECT_EQ(obs.size(), 11u + 15u + 8u);
  std::size_t changes = 0, right_only = 0;
  for (const LaneChoiceObservation& o : obs) {
    EXPECT_EQ(o.group, 7);
    ASSERT_EQ(o.options.size(), 1u);  // two lanes: one neighbour lane each
    right_only += o.options[0].to_left ? 0 : 1;
    if (o.chosen < 0) continue;
    ++changes;
    EXPECT_TRUE(o.options[0].to_left);
  }
  EXPECT_EQ(changes, 1u);
  EXPECT_EQ(right_only, 4u + 8u);  // A back in lane 1 at 13..16 s, and C

  // A at t = 0: its leader B 45 m ahead at its own speed, C 195 m ahead in lane 1, no followers;
  // desired speed the car default (36 m/s, above A's 25).
  IdmParams idm = options.idm;
  idm.v0 = options.car_desired_speed_mps;
  const LaneChoiceOption& first = obs[0].options[0];
  EXPECT_NEAR(first.self_gain, IdmAcceleration(idm, 25, 195, 30) - IdmAcceleration(idm, 25, 45, 25),
              1e-6);
  EXPECT_NEAR(first.others_gain, 0.0, 1e-12);
}

TEST(LaneKeepingOffsetsTest, OffsetsFromTheLaneCentreAtTheFileRateAwayFromCrossings) {
  SceneBuilder b;
  const double c1 = b.Centre(1);
  const auto weave = [c1](double t) { return c1 + 0.2 * std::sin(0.5 * t); };
  b.Add(1, 4.0, 0, 20, Moving(10, 20), weave);
  b.Add(9, 4.0, 0, 20, Moving(100, 25), ChangeToLane1(b));
  const Recording rec = b.Build(/*source_rate=*/5.0);
  EXPECT_DOUBLE_EQ(LaneKeepingOffsetStep(rec), 0.2);
  const std::vector<LaneCrossing> crossings = FindLaneCrossings(rec);
  const auto series = LaneKeepingOffsets(rec, crossings);
  // Vehicle 1: every other frame of its 20 s. Vehicle 9 crosses near t = 7.5 s: only t >= 12.5 s
  // is 5 s away, 7.5 s of lane keeping (the part before the crossing is shorter than 6 s).
  ASSERT_EQ(series.size(), 2u);
  ASSERT_EQ(series[0].size(), 101u);
  for (std::size_t k = 0; k < series[0].size(); ++k) {
    EXPECT_NEAR(series[0][k], 0.2 * std::sin(0.5 * 0.2 * static_cast<double>(k)), 1e-9);
  }
  for (double v : series[1]) EXPECT_NEAR(v, 0.0, 1e-9);
  EXPECT_NEAR(static_cast<double>(series[1].size()), 38.0, 1.0);
}

TEST(LaneChangeRatesTest, VehicleKmAndCrossingsPerLaneDensityAndClass) {
  const Recording rec = GapScene();
  LaneChangeRates rates;
  rates.density_edges = {0, 2, 100};
  AccumulateLaneChangeRates(TrafficIndex(rec), FindLaneCrossings(rec), rates);
  ASSERT_EQ(rates.lanes.size(), 2u);
  double total_km = 0;
  std::size_t changes = 0;
  for (std::size_t i = 0; i < rates.lanes.size(); ++i) {
    total_km += rates.per_lane[i].vehicle_km;
    changes += rates.per_lane[i].lane_changes;
    if (rates.lanes[i] == 2) {
      EXPECT_EQ(rates.per_lane[i].lane_changes, 1u);
    }
  }
  // Three vehicles at 20 m/s and one at 25 m/s for 20 s, all cars.
  EXPECT_NEAR(total_km, (3 * 400 + 500) / 1000.0, 1e-9);
  ASSERT_EQ(rates.per_lane_class_km.size(), rates.lanes.size());
  for (std::size_t i = 0; i < rates.lanes.size(); ++i) {
    EXPECT_DOUBLE_EQ(rates.per_lane_class_km[i][0], rates.per_lane[i].vehicle_km);
    EXPECT_DOUBLE_EQ(rates.per_lane_class_km[i][1], 0.0);
  }
  EXPECT_EQ(changes, 1u);
  // Four vehicles on 2 x 600 m of lane: 3.33 veh/km/lane, all in the second bin.
  EXPECT_NEAR(rates.per_density[1].vehicle_km, total_km, 1e-9);
  EXPECT_EQ(rates.per_density[1].lane_changes, 1u);
  EXPECT_EQ(rates.per_class[0].lane_changes, 1u);
  EXPECT_NEAR(rates.per_class[1].vehicle_km, 0.0, 1e-12);
  rates.density_edges = {1.0};
  EXPECT_THROW(AccumulateLaneChangeRates(TrafficIndex(rec), {}, rates), std::invalid_argument);
}

}  // namespace
}  // namespace mpdm
