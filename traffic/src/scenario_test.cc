#include "mpdm/traffic/scenario.h"

#include <gtest/gtest.h>

#include <string>

#include "mpdm/common/error.h"
#include "mpdm/common/lane_estimation.h"
#include "mpdm/common/road.h"

namespace mpdm {
namespace {

TEST(ScenarioTest, EveryScenarioValidatesAndBuildsItsRoad) {
  for (const std::string& name : ScenarioNames()) {
    SCOPED_TRACE(name);
    const ScenarioSpec s = MakeScenario(name);
    EXPECT_EQ(s.name, name);
    EXPECT_FALSE(s.description.empty());
    EXPECT_NO_THROW(Validate(s));
    const Road road = Road::FromSpec(s.road);
    EXPECT_EQ(road.location(), s.location);
    // The location is one the lane estimation knows, so recordings of the output get the same
    // lane kinds back.
    const LocationProfile* profile = FindLocationProfile(s.location);
    ASSERT_NE(profile, nullptr);
    EXPECT_EQ(profile->main_lanes, s.road.main_lanes);
    for (int id = 1; id <= s.road.main_lanes; ++id) {
      ASSERT_TRUE(road.IsMain(id));
      EXPECT_DOUBLE_EQ(road.lane(id).s_begin, 0.0);
      EXPECT_DOUBLE_EQ(road.lane(id).s_end, s.road.length);
      EXPECT_DOUBLE_EQ(road.lane(id).width(100.0), s.road.lane_width);
    }
  }
}

TEST(ScenarioTest, Us101HasRampsAuxiliaryAndOffRampInOneSlot) {
  for (const char* name : {"us101-free", "us101-dense", "us101-congested"}) {
    SCOPED_TRACE(name);
    const ScenarioSpec s = MakeScenario(name);
    EXPECT_EQ(s.location, "us-101-sim");
    EXPECT_EQ(s.road.main_lanes, 5);
    EXPECT_NEAR(s.road.length, 640.0, 1e-9);
    const Road road = Road::FromSpec(s.road);
    ASSERT_EQ(road.lanes().size(), 8u);
    EXPECT_EQ(road.lane(6).kind, LaneKind::kAuxiliary);
    EXPECT_EQ(road.lane(7).kind, LaneKind::kOnRamp);
    EXPECT_EQ(road.lane(8).kind, LaneKind::kOffRamp);
    // On-ramp at the start, auxiliary lane in the middle, off-ramp at the end, end to end.
    EXPECT_DOUBLE_EQ(road.lane(7).s_begin, 0.0);
    EXPECT_DOUBLE_EQ(road.lane(7).s_end, road.lane(6).s_begin);
    EXPECT_DOUBLE_EQ(road.lane(6).s_end, road.lane(8).s_begin);
    EXPECT_DOUBLE_EQ(road.lane(8).s_end, s.road.length);
    // All three right of lane 5, in the same lateral slot.
    EXPECT_EQ(road.RightOf(5, 50.0), 7);
    EXPECT_EQ(road.RightOf(5, 300.0), 6);
    EXPECT_EQ(road.RightOf(5, 600.0), 8);
    EXPECT_DOUBLE_EQ(road.lane(6).centre_offset(300.0), road.lane(7).centre_offset(50.0));
    EXPECT_DOUBLE_EQ(road.lane(6).centre_offset(300.0), road.lane(8).centre_offset(600.0));
    EXPECT_NEAR(road.lane(6).centre_offset(300.0), -5.5 * 3.66, 1e-9);
    EXPECT_GT(s.exit_fraction, 0.0);
    EXPECT_GT(s.onramp_inflow, 0.0);
  }
}

TEST(ScenarioTest, I80HasSixMainLanesAndAnEndingOnRamp) {
  for (const char* name : {"i80-free", "i80-dense", "i80-congested"}) {
    SCOPED_TRACE(name);
    const ScenarioSpec s = MakeScenario(name);
    EXPECT_EQ(s.location, "i-80-sim");
    const Road road = Road::FromSpec(s.road);
    ASSERT_EQ(road.lanes().size(), 7u);
    EXPECT_EQ(road.lane(7).kind, LaneKind::kOnRamp);
    EXPECT_DOUBLE_EQ(road.lane(7).s_begin, 0.0);
    EXPECT_LT(road.lane(7).s_end, s.road.length);
    EXPECT_EQ(road.RightOf(6, 100.0), 7);
    EXPECT_EQ(road.LeftOf(7, 100.0), 6);
    // Past its end nothing continues the ramp: its vehicles must have merged left.
    EXPECT_EQ(road.RightOf(6, road.lane(7).s_end + 10.0), std::nullopt);
    EXPECT_EQ(s.exit_fraction, 0.0);
  }
}

TEST(ScenarioTest, HighDIsThreeStraightLanesWithTrucksAndItsOwnPopulation) {
  for (const char* name : {"highd-free", "highd-dense", "highd-congested"}) {
    SCOPED_TRACE(name);
    const ScenarioSpec s = MakeScenario(name);
    const Road road = Road::FromSpec(s.road);
    EXPECT_EQ(road.lanes().size(), 3u);  // main lanes only: no ramps
    // The drone's 420 m, with road before and after them simulated but not recorded.
    EXPECT_DOUBLE_EQ(s.observed_s_end - s.observed_s_begin, 420.0);
    EXPECT_GE(s.observed_s_begin, 250.0);
    EXPECT_GE(s.road.length - s.observed_s_end, 100.0);
    EXPECT_DOUBLE_EQ(s.road.curvature, 0.0);
    EXPECT_EQ(s.population, "population_highd.json");
    EXPECT_GE(s.truck_share, 0.15);  // highD's recordings: 15-27 %
    EXPECT_EQ(s.exit_fraction, 0.0);
  }
  EXPECT_EQ(MakeScenario("us101-free").population, "population.json");
}

TEST(ScenarioTest, DemandGrowsFromFreeToCongestedAndOnlyCongestedHasTheBottleneck) {
  for (const char* site : {"us101", "i80"}) {
    SCOPED_TRACE(site);
    const ScenarioSpec free = MakeScenario(std::string(site) + "-free");
    const ScenarioSpec dense = MakeScenario(std::string(site) + "-dense");
    const ScenarioSpec congested = MakeScenario(std::string(site) + "-congested");
    EXPECT_LT(free.mainline_inflow, dense.mainline_inflow);
    EXPECT_LT(dense.mainline_inflow, congested.mainline_inflow);
    EXPECT_GE(congested.mainline_inflow, 2000.0);
    EXPECT_FALSE(free.bottleneck.has_value());
    EXPECT_FALSE(dense.bottleneck.has_value());
    ASSERT_TRUE(congested.bottleneck.has_value());
    const BottleneckSpec& b = *congested.bottleneck;
    EXPECT_DOUBLE_EQ(b.s_end, congested.road.length);  // the discharge end of the section
    // The cap swings inside the 5-19 m/s band of stop-and-go waves.
    EXPECT_GE(b.speed - b.wave_amplitude, 5.0);
    EXPECT_LE(b.speed + b.wave_amplitude, 20.0);
  }
}

TEST(ScenarioTest, UnknownNameListsTheKnownOnes) {
  try {
    MakeScenario("us101-rush");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("us101-rush"), std::string::npos) << what;
    for (const std::string& name : ScenarioNames()) {
      EXPECT_NE(what.find(name), std::string::npos) << name << " missing from: " << what;
    }
  }
}

TEST(ScenarioTest, ValidateNamesTheBadField) {
  ScenarioSpec s = MakeScenario("i80-free");
  s.mainline_inflow = -5;
  EXPECT_THROW(Validate(s), InputError);

  s = MakeScenario("i80-free");
  s.exit_fraction = 0.1;  // I-80 has no off-ramp
  try {
    Validate(s);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("exit_fraction"), std::string::npos) << e.what();
  }

  s = MakeScenario("us101-congested");
  s.bottleneck->s_end = s.road.length + 50;
  EXPECT_THROW(Validate(s), InputError);

  s = MakeScenario("us101-free");
  s.road.location = "elsewhere";
  EXPECT_THROW(Validate(s), InputError);

  s = MakeScenario("highd-free");
  s.observed_s_end = s.road.length + 1;  // a view beyond the road
  try {
    Validate(s);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("observed_s_begin"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace mpdm
