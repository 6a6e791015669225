#include "mpdm/traffic/generator.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "mpdm/common/error.h"
#include "mpdm/common/ngsim.h"
#include "mpdm/common/recording.h"
#include "mpdm/common/road.h"
#include "mpdm/common/units.h"

namespace mpdm {
namespace {

GeneratorOptions Options(double minutes, double warmup_s, std::uint64_t seed = 1) {
  GeneratorOptions o;
  o.minutes = minutes;
  o.warmup_s = warmup_s;
  o.seed = seed;
  return o;
}

std::string Csv(const NgsimTable& t) {
  std::ostringstream out;
  WriteNgsimCsv(t, out);
  return out.str();
}

// Rows by (frame, vehicle).
std::map<std::pair<std::int64_t, std::int64_t>, const NgsimRow*> Index(const NgsimTable& t) {
  std::map<std::pair<std::int64_t, std::int64_t>, const NgsimRow*> index;
  for (const NgsimRow& r : t.rows) index[{r.frame_id, r.vehicle_id}] = &r;
  return index;
}

TEST(GeneratorTest, SameSeedSameTableOtherSeedOtherTable) {
  const ScenarioSpec s = MakeScenario("us101-free");
  const GeneratedTraffic a = GenerateTraffic(s, Options(0.25, 20, 7));
  const GeneratedTraffic b = GenerateTraffic(s, Options(0.25, 20, 7));
  const GeneratedTraffic c = GenerateTraffic(s, Options(0.25, 20, 8));
  ASSERT_FALSE(a.table.rows.empty());
  EXPECT_EQ(Csv(a.table), Csv(b.table));
  EXPECT_EQ(a.recorded.lane_changes_completed, b.recorded.lane_changes_completed);
  EXPECT_NE(Csv(a.table), Csv(c.table));
}

TEST(GeneratorTest, WrittenTableFollowsNgsimConventions) {
  const ScenarioSpec s = MakeScenario("us101-dense");
  GeneratorOptions o = Options(0.5, 40);
  // Without measurement noise every written value can be checked exactly against geometry.
  o.population.noise_longitudinal_m = 0.0;
  o.population.noise_lateral_m = 0.0;
  const GeneratedTraffic g = GenerateTraffic(s, o);
  const NgsimTable& t = g.table;
  ASSERT_FALSE(t.rows.empty());
  for (int c = 0; c < kNgsimColumnCount; ++c) EXPECT_TRUE(t.present[c]) << c;
  ASSERT_EQ(t.locations, std::vector<std::string>{"us-101-sim"});
  const Road road = Road::FromSpec(s.road);
  const auto index = Index(t);
  EXPECT_EQ(index.size(), t.rows.size()) << "one row per vehicle and frame";

  std::map<std::int64_t, int> frames;
  for (const NgsimRow& r : t.rows) ++frames[r.vehicle_id];
  std::int64_t first_frame = t.rows.front().frame_id, last_frame = first_frame;
  for (const NgsimRow& r : t.rows) {
    first_frame = std::min(first_frame, r.frame_id);
    last_frame = std::max(last_frame, r.frame_id);
    ASSERT_EQ(r.total_frames, frames[r.vehicle_id]);
    ASSERT_EQ(r.global_time_ms, kGlobalTimeEpochMs + 100 * r.frame_id);
    ASSERT_TRUE(r.vehicle_class >= 1 && r.vehicle_class <= 3);
    ASSERT_EQ(r.location, 0);
    ASSERT_EQ(r.direction, s.direction);
    // Geometry: Local_Y is the FRONT, Local_X the centre, Lane_ID the lane holding the centre.
    const double centre_s = r.local_y * kFeetToMeters - 0.5 * r.length * kFeetToMeters;
    const double centre_d = -r.local_x * kFeetToMeters;
    // (Within the 0.001 ft the table is written with, a centre on a dividing line may round
    // into the other lane.)
    const double to_line = std::abs(std::remainder(centre_d, 3.66));
    if (to_line > 1e-3) {
      ASSERT_EQ(r.lane_id, road.LaneAt(centre_s, centre_d).value_or(0))
          << "vehicle " << r.vehicle_id << " frame " << r.frame_id;
    }
    const GlobalPoint gp = GlobalFromLocal(r.local_x, r.local_y);
    ASSERT_NEAR(r.global_x, gp.x, 1e-3);
    ASSERT_NEAR(r.global_y, gp.y, 1e-3);
    // Headways: front to front to the preceding vehicle in the same lane.
    if (r.preceding != 0) {
      const NgsimRow& p = *index.at({r.frame_id, r.preceding});
      ASSERT_EQ(p.lane_id, r.lane_id);
      ASSERT_NEAR(r.space_headway, p.local_y - r.local_y, 2e-3);
      ASSERT_GT(r.space_headway, 0.0);
      ASSERT_EQ(p.following, r.vehicle_id);
      if (r.velocity >= 0.1) {
        ASSERT_NEAR(r.time_headway, r.space_headway / r.velocity, 2e-3);
      }
    } else {
      ASSERT_EQ(r.space_headway, 0.0);
      ASSERT_EQ(r.time_headway, 9999.99);
    }
  }
  EXPECT_EQ(first_frame, 1);
  EXPECT_EQ(last_frame, 300);  // 0.5 min at 10 Hz

  // One vehicle by hand: the first row of the first vehicle seen in lane 3.
  const NgsimRow* one = nullptr;
  for (const NgsimRow& r : t.rows) {
    if (r.lane_id == 3 && r.preceding != 0) {
      one = &r;
      break;
    }
  }
  ASSERT_NE(one, nullptr);
  // Lane 3 of 3.66 m lanes spans 7.32-10.98 m from the left edge, i.e. 24.0-36.0 ft.
  EXPECT_GT(one->local_x, 7.32 / kFeetToMeters);
  EXPECT_LT(one->local_x, 10.98 / kFeetToMeters);
  EXPECT_GT(one->length, 2.0 / kFeetToMeters);
  EXPECT_LT(one->length, 21.0 / kFeetToMeters);
  const NgsimRow& ahead = *index.at({one->frame_id, one->preceding});
  // No other vehicle in lane 3 between the two fronts.
  for (const NgsimRow& r : t.rows) {
    if (r.frame_id != one->frame_id || r.lane_id != 3 || r.vehicle_id == one->vehicle_id) continue;
    EXPECT_FALSE(r.local_y > one->local_y && r.local_y < ahead.local_y) << r.vehicle_id;
  }
  // The front-to-front headway exceeds the preceding vehicle's length (no overlap).
  EXPECT_GT(one->space_headway, ahead.length);
}

TEST(GeneratorTest, MeasurementNoiseIsOnlyOnTheWrittenPositions) {
  const ScenarioSpec s = MakeScenario("us101-free");
  GeneratorOptions clean = Options(0.25, 20, 3);
  clean.population.noise_longitudinal_m = 0.0;
  clean.population.noise_lateral_m = 0.0;
  GeneratorOptions noisy = Options(0.25, 20, 3);
  noisy.population.noise_longitudinal_m = 0.3;
  noisy.population.noise_lateral_m = 0.1;
  const GeneratedTraffic a = GenerateTraffic(s, clean);
  const GeneratedTraffic b = GenerateTraffic(s, noisy);
  // The same traffic (noise does not feed back into the simulation) ...
  ASSERT_EQ(a.table.rows.size(), b.table.rows.size());
  double sx = 0, sy = 0;
  for (std::size_t i = 0; i < a.table.rows.size(); ++i) {
    const NgsimRow& ra = a.table.rows[i];
    const NgsimRow& rb = b.table.rows[i];
    ASSERT_EQ(ra.vehicle_id, rb.vehicle_id);
    ASSERT_EQ(ra.velocity, rb.velocity);
    sx += std::pow((rb.local_x - ra.local_x) * kFeetToMeters, 2);
    sy += std::pow((rb.local_y - ra.local_y) * kFeetToMeters, 2);
  }
  // ... observed with the requested noise (the sample standard deviation of ~10^4 draws is
  // within a few percent of the true one).
  const double n = static_cast<double>(a.table.rows.size());
  EXPECT_NEAR(std::sqrt(sx / n), 0.1, 0.01);
  EXPECT_NEAR(std::sqrt(sy / n), 0.3, 0.03);
}

TEST(GeneratorTest, FreeFlowDemandEntersAsDemanded) {
  // Two minutes of free flow from an empty road (no warm-up, so every arrival is counted).
  const ScenarioSpec s = MakeScenario("us101-free");
  const GeneratedTraffic g = GenerateTraffic(s, Options(2.0, 0.0, 11));
  // Arrivals per lane are a renewal process with shifted exponential headways h = h0 + Exp:
  // over T seconds the count has mean T / E[h] and variance T Var[h] / E[h]^3.
  const double T = 120.0;
  double mean = 0, var = 0;
  const auto add = [&](double vph) {
    const double eh = 3600.0 / vph;
    const double shift = std::min(s.min_headway_s, 0.9 * eh);
    mean += T / eh;
    var += T * (eh - shift) * (eh - shift) / (eh * eh * eh);
  };
  for (int k = 0; k < s.road.main_lanes; ++k) add(s.mainline_inflow);
  add(s.onramp_inflow);
  const double sd = std::sqrt(var);  // about 11 vehicles around a mean of 220
  EXPECT_NEAR(static_cast<double>(g.recorded.arrived), mean, 4 * sd);
  // Nothing is lost: whatever arrived entered, or is still waiting at the end.
  EXPECT_EQ(g.recorded.spawned + g.never_entered, g.recorded.arrived);
  EXPECT_LE(g.never_entered, 10);
  EXPECT_EQ(g.recorded.collisions + g.warmup.collisions, 0);
  EXPECT_EQ(g.recorded.removed_off_road, 0);
  EXPECT_GT(g.mean_speed_mps, 20.0);
}

TEST(GeneratorTest, ShortDenseRunHasNoCollisions) {
  const GeneratedTraffic g = GenerateTraffic(MakeScenario("us101-dense"), Options(1.0, 60, 5));
  EXPECT_EQ(g.warmup.collisions, 0);
  EXPECT_EQ(g.recorded.collisions, 0);
  EXPECT_GT(g.recorded.lane_changes_completed, 10);
  EXPECT_GT(g.recorded.mandatory_completed, 0);
  EXPECT_GT(g.recorded.discretionary_completed, 0);
  EXPECT_EQ(g.recorded.removed_off_road, 0);
  EXPECT_GE(g.recorded.lane_changes_started,
            g.recorded.lane_changes_completed + g.recorded.lane_changes_aborted - 10);
}

TEST(GeneratorTest, TruckShareIsOfAllVehiclesThoughTrucksKeepOutOfLaneOne) {
  ScenarioSpec s = MakeScenario("highd-dense");
  s.truck_share = 0.3;
  const GeneratedTraffic g = GenerateTraffic(s, Options(10.0, 60, 4));
  std::map<std::int64_t, int> class_of;
  std::map<std::int64_t, int> first_lane;
  for (const NgsimRow& r : g.table.rows) {
    class_of.emplace(r.vehicle_id, r.vehicle_class);
    first_lane.emplace(r.vehicle_id, r.lane_id);
  }
  int trucks = 0, trucks_entering_lane1 = 0;
  for (const auto& [id, cls] : class_of) {
    trucks += cls == 3 ? 1 : 0;
    trucks_entering_lane1 += cls == 3 && first_lane[id] == 1 ? 1 : 0;
  }
  const double n = static_cast<double>(class_of.size());
  ASSERT_GT(n, 500);
  // Binomial sd at n ~ 700: 0.017.
  EXPECT_NEAR(trucks / n, 0.3, 0.06);
  EXPECT_LT(trucks_entering_lane1, trucks / 20);
}

TEST(GeneratorTest, RampVehiclesLeaveTheEndingOnRampBeforeItEnds) {
  const ScenarioSpec s = MakeScenario("i80-free");
  const GeneratedTraffic g = GenerateTraffic(s, Options(1.0, 60, 2));
  const Road road = Road::FromSpec(s.road);
  // Local_Y carries the measurement noise of the default population: a front at the ramp's end
  // may be written up to a few noise sds beyond it.
  const double ramp_end_ft =
      (road.lane(7).s_end + 4 * DefaultPopulation().noise_longitudinal_m) * kMetersToFeet;
  std::map<std::int64_t, std::vector<const NgsimRow*>> tracks;
  std::int64_t last_frame = 0;
  for (const NgsimRow& r : g.table.rows) {
    tracks[r.vehicle_id].push_back(&r);
    last_frame = std::max(last_frame, r.frame_id);
    if (r.lane_id == 7) {
      ASSERT_LE(r.local_y, ramp_end_ft) << "vehicle " << r.vehicle_id;
    }
  }
  int merged = 0;
  for (const auto& [id, rows] : tracks) {
    const bool on_ramp =
        std::any_of(rows.begin(), rows.end(), [](const NgsimRow* r) { return r->lane_id == 7; });
    // A ramp vehicle that left the section before the end of the run left it on a main lane,
    // after crossing into lane 6.
    if (!on_ramp || rows.back()->frame_id == last_frame) continue;
    EXPECT_LE(rows.back()->lane_id, 6) << "vehicle " << id;
    EXPECT_TRUE(
        std::any_of(rows.begin(), rows.end(), [](const NgsimRow* r) { return r->lane_id == 6; }));
    ++merged;
  }
  EXPECT_GT(merged, 0);
  EXPECT_GT(g.recorded.mandatory_completed, 0);
  EXPECT_EQ(g.recorded.removed_off_road, 0);
  EXPECT_EQ(g.recorded.collisions + g.warmup.collisions, 0);
}

TEST(GeneratorTest, ExitingVehiclesReachTheOffRampThroughTheAuxiliaryLane) {
  const GeneratedTraffic g = GenerateTraffic(MakeScenario("us101-free"), Options(1.0, 60, 4));
  EXPECT_GT(g.recorded.exited_offramp, 0);
  EXPECT_LT(g.recorded.missed_exits, g.recorded.exited_offramp);
  std::map<std::int64_t, std::vector<int>> lanes;
  std::map<std::int64_t, std::int64_t> final_frame;
  std::int64_t last_frame = 0;
  for (const NgsimRow& r : g.table.rows) {
    lanes[r.vehicle_id].push_back(r.lane_id);
    final_frame[r.vehicle_id] = std::max(final_frame[r.vehicle_id], r.frame_id);
    last_frame = std::max(last_frame, r.frame_id);
  }
  // Every vehicle gone before the end of the run left the road where it was last seen: those
  // last seen on the off-ramp left by it, even when the last step took them past its end.
  long left_by_offramp = 0, left = 0;
  for (const auto& [id, seq] : lanes) {
    if (final_frame[id] == last_frame) continue;
    ++left;
    if (seq.back() == 8) ++left_by_offramp;
  }
  EXPECT_EQ(left, g.recorded.exited);
  EXPECT_EQ(left_by_offramp, g.recorded.exited_offramp);
  int via_offramp = 0;
  for (const auto& [id, seq] : lanes) {
    const auto first8 = std::find(seq.begin(), seq.end(), 8);
    if (first8 == seq.end() || first8 == seq.begin()) continue;  // no off-ramp, or started on it
    // The off-ramp is reached from the auxiliary lane only (no crossing of the gore).
    EXPECT_EQ(*(first8 - 1), 6) << "vehicle " << id;
    ++via_offramp;
  }
  EXPECT_GT(via_offramp, 0);
}

TEST(GeneratorTest, RecordingsOfTheOutputFindTheCountedLaneChanges) {
  const GeneratedTraffic g = GenerateTraffic(MakeScenario("us101-free"), Options(1.5, 60, 9));
  const std::vector<Recording> recordings = BuildRecordings(g.table);
  ASSERT_EQ(recordings.size(), 1u);
  const Recording& rec = recordings[0];
  EXPECT_EQ(rec.location, "us-101-sim");
  const auto crossings = static_cast<long>(FindLaneCrossings(rec, /*main_only=*/true).size());
  const long counted = g.recorded.main_lane_changes_completed;
  ASSERT_GT(counted, 20);
  // Differences come only from the edges: changes under way when recording starts or that the
  // end of the road or of the run cuts short of the 1 s the new lane must be held.
  EXPECT_NEAR(static_cast<double>(crossings), static_cast<double>(counted),
              3.0 + 0.1 * static_cast<double>(counted));
}

TEST(GeneratorTest, ReportsProgressAndRejectsBadOptions) {
  GeneratorOptions o = Options(0.1, 5);
  std::vector<double> seen;
  o.progress = [&seen](double done, double total) {
    seen.push_back(done);
    EXPECT_DOUBLE_EQ(total, 11.0);
  };
  const GeneratedTraffic g = GenerateTraffic(MakeScenario("i80-free"), o);
  ASSERT_FALSE(seen.empty());
  EXPECT_TRUE(std::is_sorted(seen.begin(), seen.end()));
  EXPECT_NEAR(seen.back(), 11.0, 1e-9);
  EXPECT_NEAR(g.simulated_s, 11.0, 1e-9);
  EXPECT_NEAR(g.recorded_s, 6.0, 1e-9);

  EXPECT_THROW(GenerateTraffic(MakeScenario("i80-free"), Options(0.0, 5)), std::invalid_argument);
  EXPECT_THROW(GenerateTraffic(MakeScenario("i80-free"), Options(1.0, -1)), std::invalid_argument);
  ScenarioSpec bad = MakeScenario("i80-free");
  bad.free_flow_speed = 0;
  EXPECT_THROW(GenerateTraffic(bad, Options(0.1, 0)), InputError);
}

}  // namespace
}  // namespace mpdm
