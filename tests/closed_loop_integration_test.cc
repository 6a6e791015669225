// Recorded closed loops on real highD traffic: the properties that make their numbers mean what
// docs/planning.md says (real data in MPDM_DATA_DIR; skipped with a message when absent).
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "mpdm/closed_loop/recorded_closed_loop.h"
#include "test_data.h"

namespace mpdm {
namespace {

// With the human as the ego nothing differs from the log, so reactive agents must be the
// recorded vehicles exactly (recorded stopped vehicles with slightly negative speeds included),
// and every metric of every episode equals the replay's. Recording 26 is the dense one.
TEST(RecordedClosedLoopIntegrationTest, ReactiveAgentsAreTheLogWhenTheHumanDrives) {
  MPDM_REQUIRE_DATA(path, "highd/26_tracks.csv.gz");
  std::vector<Recording> recs = LoadRecordings(path);
  std::vector<std::vector<LaneCrossing>> crossings;
  for (const Recording& r : recs) crossings.push_back(FindLaneCrossings(r));
  const std::vector<RecordedEpisode> episodes = FindRecordedEpisodes(recs, crossings);
  ASSERT_GT(episodes.size(), 1000u);  // every 8th is run
  RecordedClosedLoopOptions o;
  o.ego = "human";
  int differing = 0;
  for (std::size_t k = 0; k < episodes.size(); k += 8) {
    o.agents = AgentMode::kLog;
    const nlohmann::json log = ToJson(RunRecordedEpisode(recs, crossings, episodes[k], o, 0));
    o.agents = AgentMode::kReactive;
    const nlohmann::json reactive = ToJson(RunRecordedEpisode(recs, crossings, episodes[k], o, 0));
    differing += log != reactive ? 1 : 0;
    EXPECT_DOUBLE_EQ(reactive.at("progress_ratio").get<double>(), 1.0);
  }
  EXPECT_EQ(differing, 0);
}

}  // namespace
}  // namespace mpdm
