#pragma once
// Real car-following episodes for the IDM calibration (calibration/fits.h): a follower and
// the one leader it follows over a contiguous stretch of time, in SI units, from
//   - the I-80 per-lane DTW tables (../shared/data/ngsim/i80_per_lane_dtw/, SOURCE.md section C),
//     which give every row's leader id, position and speed;
//   - NGSIM tables with Space_Headway but no Preceding column (the US-101 subset tracks), where
//     the leader is reconstructed from the follower's own position plus the headway.

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "mpdm/common/ngsim.h"

namespace mpdm {

// Positions are along the road (m, the NGSIM Local_Y axis), sampled every dt from t = 0.
struct CarFollowingEpisode {
  std::string source;  // file the episode came from
  std::int64_t follower_id = 0;
  std::int64_t leader_id = 0;      // 0 when the file does not name the leader (reconstructed)
  std::int64_t first_time = 0;     // time stamp / Frame_ID of the first sample
  double dt = 0.1;                 // s
  double leader_length_m = 4.5;    // assumed: neither source gives it
  std::vector<double> follower_x;  // follower FRONT bumper
  std::vector<double> follower_v;  // m/s
  std::vector<double> leader_x;    // leader REAR bumper
  std::vector<double> leader_v;    // m/s

  std::size_t size() const { return follower_x.size(); }
  double duration_s() const { return size() < 2 ? 0.0 : static_cast<double>(size() - 1) * dt; }
  // Bumper-to-bumper gap at sample i (m).
  double Gap(std::size_t i) const { return leader_x[i] - follower_x[i]; }
};

struct CarFollowingOptions {
  double min_duration_s = 15.0;  // shorter episodes carry too little dynamics to fit IDM
  double leader_length_m = 4.5;  // neither source records lengths; NGSIM's typical car
  // Speeds are Savitzky-Golay derivatives of the positions (the recordings' rule: the files'
  // speed columns are noisy or, in the subset tracks, inconsistent with the smoothed positions).
  int smoothing_half_window = 7;
  // Headway tables: a one-frame change of the front-to-front headway beyond this is a new leader
  // (no real relative speed moves a leader 3 m in 0.1 s).
  double leader_jump_m = 3.0;
  // Headway tables: frames this close to a change of the follower's lane (Local_X in 12-ft
  // lanes), or with a lateral speed above max_lateral_speed_mps, are not car following.
  double lane_change_margin_s = 3.0;
  double max_lateral_speed_mps = 0.5;
  double lane_width_ft = 12.0;
};

// One row of a DTW file, in the file's units (feet, mph, 0.1 s). Neighbour ids are -1 (or 0)
// for none, and their other fields are then 0.
struct DtwRow {
  std::int64_t vehicle_id = 0;
  int vehicle_type = 0;  // 1 motorcycle, 2 auto, 3 truck
  int start_lane = 0;
  std::int64_t time_stamp = 0;  // 0.1 s
  double local_y_ft = 0, calculated_speed_mph = 0, speed_mph = 0, acceleration = 0;
  std::int64_t preceding_id = -1;
  double preceding_local_y_ft = 0, preceding_calculated_speed_mph = 0, preceding_speed_mph = 0,
         preceding_acceleration = 0;
  std::int64_t following_id = -1;
  double following_local_y_ft = 0, following_calculated_speed_mph = 0, following_speed_mph = 0,
         following_acceleration = 0;
  std::size_t line = 0;  // 1-based line in the file, for messages
};

struct DtwTable {
  std::string source;
  std::vector<DtwRow> rows;  // data rows in file order (blank separators dropped)
  std::size_t vehicles = 0;  // vehicle blocks (rows carrying a vehicle_id)
};

// Parses a DTW file held in memory. The vehicle id, type and start lane appear only on a
// vehicle's first row and carry over to the following rows until a blank line. A neighbour
// without id (-1/0) is written with 3 zero fields instead of 4; both forms are accepted.
// Throws FileError ("SOURCE:LINE: reason") for a missing or wrong header, a row with the wrong
// number of fields, a non-numeric field, or a continuation row before any vehicle id.
DtwTable ParseDtw(std::string_view text, std::string_view source);
// Reads a file; FileError when it cannot be opened, or as ParseDtw.
DtwTable ReadDtwFile(const std::string& path);

// Episodes of every follower with a real leader, split where the leader or the follower changes
// or time stamps jump (rows whose bumper gap is not positive are left out); positions in SI with
// the leader's rear = its front minus options.leader_length_m. Episodes shorter than
// options.min_duration_s are dropped.
std::vector<CarFollowingEpisode> DtwEpisodes(const DtwTable& table,
                                             const CarFollowingOptions& options = {});

// Episodes from an NGSIM table with Local_Y and Space_Headway (front-to-front) and no Preceding
// column: the leader's front is Local_Y + Space_Headway and its speed the derivative of that.
// Rows without a leader (Space_Headway 0), leader changes (a headway jump, see options), frame
// gaps and the follower's own lane changes split the episodes. Throws InputError naming the
// source when the table lacks Space_Headway.
std::vector<CarFollowingEpisode> HeadwayEpisodes(const NgsimTable& table,
                                                 const CarFollowingOptions& options = {});

}  // namespace mpdm
