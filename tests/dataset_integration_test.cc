// The behaviour dataset of the real US-101 tracks in MPDM_DATA_DIR.
#include <map>
#include <set>

#include <gtest/gtest.h>

#include "mpdm/prediction/dataset.h"
#include "test_data.h"

namespace mpdm {
namespace {

TEST(RealDatasetTest, Us101TracksGiveTheLaneChangesOfSourceMd) {
  MPDM_REQUIRE_DATA(path, "ngsim/us101_0750am-0805am_subset370veh.csv");
  const std::vector<std::string> files = {path};
  const BehaviorDataset ds = LoadDataset(files, {}, "");
  // SOURCE.md counts 162 left and 78 right changes between lanes 1-5 (from Local_X, 12-ft lanes).
  // An LC event also needs 8 s of track before the crossing and 2 s after, which the subset's
  // tracks (entering the section 0-60 ft in, about 45 s long) mostly have.
  int left = 0, right = 0, lk = 0;
  for (const BehaviorEvent& e : ds.events()) {
    if (e.type == EventType::kLaneKeep) {
      ++lk;
    } else {
      (e.direction == Behavior::kLeft ? left : right)++;
    }
  }
  EXPECT_GE(left, 0.75 * 162);
  EXPECT_LE(left, 1.15 * 162);
  EXPECT_GE(right, 0.75 * 78);
  EXPECT_LE(right, 1.15 * 78);
  EXPECT_GT(lk, 0);
  RecordProperty("lc_left", left);
  RecordProperty("lc_right", right);
  RecordProperty("lk", lk);
  // Vehicle-disjoint split.
  std::map<std::int64_t, std::set<Split>> splits;
  for (const BehaviorSample& s : ds.samples()) {
    splits[ds.recordings()[s.recording].tracks[s.track].vehicle_id].insert(s.split);
  }
  for (const auto& [id, set] : splits) EXPECT_EQ(set.size(), 1u) << id;
}

}  // namespace
}  // namespace mpdm
