#include "mpdm/planner/config.h"

#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "mpdm/common/error.h"

namespace mpdm {
namespace {

TEST(PlannerConfigTest, DefaultsAreValidAndRoundTripThroughJson) {
  const PlannerConfig defaults;
  EXPECT_NO_THROW(Validate(defaults));
  const nlohmann::json j = ToJson(defaults);
  EXPECT_EQ(j.at("weights").at("collision").get<double>(), defaults.weights.collision);
  EXPECT_EQ(j.at("ego").at("idm_time_gap").get<double>(), defaults.ego.idm.T);
  EXPECT_EQ(ToJson(PlannerConfigFromJson(j)), j);
}

TEST(PlannerConfigTest, ShippedFileHoldsTheDefaults) {
  // planner/data/planner.json documents the defaults; it must not drift from them.
  EXPECT_EQ(ToJson(LoadPlannerConfig(MPDM_PLANNER_CONFIG_FILE)), ToJson(PlannerConfig{}));
}

TEST(PlannerConfigTest, ShippedHorizonSixVariantChangesOnlyItsTwoKeys) {
  // planner/data/planner-horizon6.json (docs/planning.md): 6 s horizon, no lane-change cost.
  PlannerConfig expected;
  expected.horizon = 6.0;
  expected.weights.lane_change = 0.0;
  EXPECT_EQ(ToJson(LoadPlannerConfig(MPDM_PLANNER_HORIZON6_FILE)), ToJson(expected));
}

TEST(PlannerConfigTest, MissingKeysKeepDefaultsAndKnownKeysApply) {
  const PlannerConfig c = PlannerConfigFromJson(
      nlohmann::json::parse(R"({"max_scenarios": 4, "weights": {"jerk": 0.5}, "seed": 7})"));
  EXPECT_EQ(c.max_scenarios, 4);
  EXPECT_EQ(c.weights.jerk, 0.5);
  EXPECT_EQ(c.seed, 7u);
  EXPECT_EQ(c.horizon, PlannerConfig{}.horizon);
}

TEST(PlannerConfigTest, TyposAndBadValuesAreRefusedByName) {
  const auto message = [](const char* text) {
    try {
      PlannerConfigFromJson(nlohmann::json::parse(text));
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(message(R"({"weights": {"colision": 1}})").find("weights.colision"), std::string::npos);
  EXPECT_NE(message(R"({"horizon": 4.1})").find("horizon"), std::string::npos);
  EXPECT_NE(message(R"({"max_scenarios": 2.5})").find("max_scenarios"), std::string::npos);
  EXPECT_NE(message(R"({"cvar_alpha": 0})").find("cvar_alpha"), std::string::npos);
  EXPECT_NE(message(R"({"weights": {"ttc": -1}})").find("weights.ttc"), std::string::npos);
  EXPECT_NE(message(R"({"dt": "fast"})").find("dt"), std::string::npos);
  EXPECT_NE(message("[1, 2]").find("object"), std::string::npos);
}

TEST(PlannerConfigTest, UnreadableFilesNameTheFile) {
  EXPECT_THROW(LoadPlannerConfig("/nonexistent/planner.json"), FileError);
  const std::string path = ::testing::TempDir() + "/bad_planner.json";
  std::ofstream(path) << "{ not json";
  try {
    LoadPlannerConfig(path);
    FAIL();
  } catch (const FileError& e) {
    EXPECT_EQ(e.file(), path);
  }
}

}  // namespace
}  // namespace mpdm
