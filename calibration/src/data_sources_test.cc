#include "mpdm/calibration/data_sources.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "mpdm/common/error.h"

namespace mpdm {
namespace {

using ::testing::HasSubstr;

std::string Write(const std::string& name, const std::string& text) {
  const std::string path = (std::filesystem::temp_directory_path() / name).string();
  std::ofstream(path) << text;
  return path;
}

TEST(CalibrationSourcesTest, ReadsEveryRoleOfAHandWrittenFile) {
  const std::string path = Write("mpdm_sources_test.json", R"({
    "description": "two files",
    "car_following_dtw": ["a/dtw1.csv", "a/dtw2.csv"],
    "us101_tracks": ["b/us101.csv"],
    "gap_features": "c/gaps.csv",
    "raw_positions": "d/raw.csv"})");
  const CalibrationSources s = LoadCalibrationSources(path);
  EXPECT_EQ(s.description, "two files");
  EXPECT_EQ(s.car_following_dtw, (std::vector<std::string>{"a/dtw1.csv", "a/dtw2.csv"}));
  EXPECT_EQ(s.us101_tracks, (std::vector<std::string>{"b/us101.csv"}));
  EXPECT_EQ(s.gap_features, "c/gaps.csv");
  EXPECT_EQ(s.raw_positions, "d/raw.csv");
  EXPECT_TRUE(s.highd.fit.empty());  // the highD part is optional
  std::filesystem::remove(path);
}

TEST(CalibrationSourcesTest, TheHighDPartNamesFitAndValidationRecordingsApart) {
  const std::string head = R"({"description": "x", "car_following_dtw": ["a.csv"],
    "us101_tracks": ["b.csv"], "gap_features": "c.csv", "raw_positions": "d.csv", )";
  const std::string path = Write("mpdm_sources_highd.json", head + R"("highd": {
    "description": "h", "fit": ["highd/01_tracks.csv.gz", "highd/26_tracks.csv.gz"],
    "validation": ["highd/06_tracks.csv.gz"]}})");
  const CalibrationSources s = LoadCalibrationSources(path);
  EXPECT_EQ(s.highd.description, "h");
  EXPECT_EQ(s.highd.fit,
            (std::vector<std::string>{"highd/01_tracks.csv.gz", "highd/26_tracks.csv.gz"}));
  EXPECT_EQ(s.highd.validation, (std::vector<std::string>{"highd/06_tracks.csv.gz"}));
  const std::string bad = Write("mpdm_sources_highd_bad.json",
                                head + R"("highd": {"description": "h", "fit": ["a.csv"]}})");
  try {
    LoadCalibrationSources(bad);
    FAIL() << "no error";
  } catch (const FileError& e) {
    EXPECT_THAT(e.what(), HasSubstr("highd.validation"));
  }
  for (const std::string& p : {path, bad}) std::filesystem::remove(p);
}

TEST(CalibrationSourcesTest, AMissingOrMistypedRoleIsAnErrorNamingIt) {
  const std::string missing = Write("mpdm_sources_missing.json", R"({
    "description": "x", "car_following_dtw": ["a.csv"], "us101_tracks": ["b.csv"],
    "gap_features": "c.csv"})");
  try {
    LoadCalibrationSources(missing);
    FAIL() << "no error";
  } catch (const FileError& e) {
    EXPECT_THAT(e.what(), HasSubstr("raw_positions"));
    EXPECT_THAT(e.what(), HasSubstr("mpdm_sources_missing.json"));
  }
  const std::string empty_list = Write("mpdm_sources_empty.json", R"({
    "description": "x", "car_following_dtw": [], "us101_tracks": ["b.csv"],
    "gap_features": "c.csv", "raw_positions": "d.csv"})");
  EXPECT_THROW(LoadCalibrationSources(empty_list), FileError);
  const std::string not_json = Write("mpdm_sources_bad.json", "{ nope");
  EXPECT_THROW(LoadCalibrationSources(not_json), FileError);
  EXPECT_THROW(LoadCalibrationSources("/nonexistent/sources.json"), FileError);
  for (const std::string& p : {missing, empty_list, not_json}) std::filesystem::remove(p);
}

TEST(CalibrationSourcesTest, TheShippedFileNamesEveryRole) {
  const CalibrationSources s = LoadCalibrationSources(DefaultCalibrationSourcesFile());
  EXPECT_EQ(s.car_following_dtw.size(), 4u);
  EXPECT_EQ(s.us101_tracks.size(), 3u);
  // highD: recordings 1, 26, 30, 36 fit; 6 (another location) only validates.
  EXPECT_EQ(s.highd.fit.size(), 4u);
  EXPECT_EQ(s.highd.validation, (std::vector<std::string>{"highd/06_tracks.csv.gz"}));
}

TEST(ReadGapFeaturesTest, ReadsTheTwoGapColumnsAndNamesBadLines) {
  const std::string path =
      (std::filesystem::temp_directory_path() / "mpdm_gap_features_test.csv").string();
  {
    std::ofstream out(path);
    out << "lc_index,ego_to_target_lane_preceding_s_distance_m,"
           "ego_to_target_lane_following_s_distance_m,gap_length_m\n"
        << "0,1.5,10.25,16.0\n"
        << "1,-0.5,3.0,8.0\n";
  }
  const GapFeatures g = ReadGapFeatures(path);
  EXPECT_EQ(g.lead_m, (std::vector<double>{1.5, -0.5}));
  EXPECT_EQ(g.lag_m, (std::vector<double>{10.25, 3.0}));
  {
    std::ofstream out(path, std::ios::app);
    out << "2,x,3.0,8.0\n";
  }
  try {
    ReadGapFeatures(path);
    FAIL() << "no error";
  } catch (const FileError& e) {
    EXPECT_EQ(e.line(), 4u);
  }
  {
    std::ofstream out(path);
    out << "a,b\n1,2\n";
  }
  EXPECT_THROW(ReadGapFeatures(path), FileError);
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace mpdm
