#pragma once
// What the calibration reads, as data: the files under the data directory and their roles
// (calibration/data/sources.json), and the readers of the formats that are not NGSIM tables.

#include <string>
#include <vector>

namespace mpdm {

// Paths relative to the data directory (../shared/data by default).
struct CalibrationSources {
  std::string description;  // of the real data, for the reports
  // I-80 per-lane DTW files (a follower and its named leader): car following.
  std::vector<std::string> car_following_dtw;
  // NGSIM US-101 tables: car following (leader from Space_Headway), lane changes, speeds and time
  // headways.
  std::vector<std::string> us101_tracks;
  std::string gap_features;   // accepted lead / lag gaps at the start of lane changes
  std::string raw_positions;  // an unsmoothed NGSIM table: the measurement noise
  // highD recordings (tracks files; highd_calibration.h): `fit` for the fits, `validation` held
  // out for the comparison with generated traffic only. Empty when the file has no "highd".
  struct HighD {
    std::string description;
    std::vector<std::string> fit, validation;
  } highd;
};

// Reads a sources file: {"description": ..., "car_following_dtw": [...], "us101_tracks": [...],
// "gap_features": ..., "raw_positions": ..., optionally "highd": {"description": ...,
// "fit": [...], "validation": [...]}}. Throws FileError naming the file and the field.
CalibrationSources LoadCalibrationSources(const std::string& path);

// The sources file of the source tree (calibration/data/sources.json).
std::string DefaultCalibrationSourcesFile();

// The lead and lag bumper gaps at the start of the lateral action
// (ngsim_lc_gap_features_demianwang/lc_gap_features_at_action_start.csv, columns
// ego_to_target_lane_preceding_s_distance_m and ego_to_target_lane_following_s_distance_m).
struct GapFeatures {
  std::vector<double> lead_m, lag_m;
};
// FileError (file:line) for a missing column or a malformed value.
GapFeatures ReadGapFeatures(const std::string& path);

}  // namespace mpdm
