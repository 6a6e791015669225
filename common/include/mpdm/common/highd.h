#pragma once
// The highD dataset (Krajewski, Bock, Kloeker, Eckstein, ITSC 2018) in its official format, read
// exactly and turned into recordings (recording.h), one per driving direction.
//
// A recording NN is three files side by side: NN_recordingMeta.csv (frame rate, location, lane
// markings), NN_tracksMeta.csv (per vehicle: size, class, driving direction) and NN_tracks.csv
// or NN_tracks.csv.gz (per vehicle and frame). Everywhere a recording is taken, a highD
// recording is named by its tracks file; the meta files are found beside it.
//
// File axes (image axes): x to the right, y DOWN, metres; x, y are the upper-left corner of the
// bounding box, `width` is the box's extent along x (the vehicle's length), `height` along y
// (its width). drivingDirection 1 (upper lanes) drives towards -x, 2 (lower lanes) towards +x.
//
// Road frame of each direction, as recording.h fixes it for every recording: x (= Frenet s)
// along the direction of travel, y (= d) to the driver's LEFT, i.e. towards the median; the
// reference line is the lane marking next to the median, from where the first vehicle of the
// recording enters to where the last leaves. Lanes are numbered from the median outwards (lane 1
// is the German fast lane), as NGSIM numbers them from the left, so that a change to a lower
// lane number is a change left (LCL) in either direction. The lanes are the markings' exact
// straight strips; nothing is estimated.
//
// Frames: whatever the file's frame rate (25 Hz in the release, 5 Hz in the shared copy), tracks
// are resampled to NGSIM's 10 Hz before anything else, so a 2 s history is 20 frames everywhere:
// file frame n is at time (n - 1) / frameRate, and recording frame k = 1, 2, ... at
// (k - 1) * 0.1 s. Positions and velocities between two file frames follow the cubic Hermite
// curve through both positions with the file's velocities as tangents (exact for cubic motion;
// highD's positions are already smooth, so nothing is smoothed), accelerations are interpolated
// linearly. A track resumes as a new segment after a gap in its file frames.

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "mpdm/common/recording.h"

namespace mpdm {

// The locationId of highD-format recordings of generated traffic (traffic/highd_recording.h); the
// release's sites are 1-6. Its recordings are located "highd-sim", those of the release "highd-L".
inline constexpr int kGeneratedHighDLocationId = 0;

// NN_recordingMeta.csv (one data row).
struct HighDRecordingMeta {
  int id = 0;
  double frame_rate = 25.0;   // Hz
  int location_id = -1;       // -1: the file has none; kGeneratedHighDLocationId: generated traffic
  double speed_limit = -1.0;  // m/s, -1: none
  double duration = 0.0;      // s
  int num_vehicles = 0, num_cars = 0, num_trucks = 0;
  std::vector<double> upper_lane_markings, lower_lane_markings;  // image y, increasing, m
};

// One row of NN_tracksMeta.csv.
struct HighDTrackMeta {
  std::int64_t id = 0;
  double width = 0.0, height = 0.0;  // bounding box along x (length) and along y (width), m
  std::int32_t initial_frame = 0, final_frame = 0, num_frames = 0;
  bool truck = false;         // class "Truck" (else "Car"; other classes are refused)
  int driving_direction = 0;  // 1 or 2
  int num_lane_changes = 0;
};

// One row of NN_tracks.csv. The neighbour and headway columns are derived data and not kept.
struct HighDTrackRow {
  std::int32_t frame = 0;
  std::int64_t id = 0;
  double x = 0, y = 0;           // upper-left corner, image axes
  double width = 0, height = 0;  // m
  double vx = 0, vy = 0;         // xVelocity, yVelocity (image axes)
  double ax = 0, ay = 0;         // xAcceleration, yAcceleration
  int lane_id = 0;               // the file's laneId (image numbering; 0 when absent)
};

struct HighDTable {
  std::string source;  // the tracks file
  HighDRecordingMeta meta;
  std::vector<HighDTrackMeta> tracks_meta;  // sorted by id
  std::vector<HighDTrackRow> rows;          // sorted by (id, frame)
};

// Parsers of each file held in memory; `source` names it in errors. Columns are found by their
// header names (any order; unknown columns are ignored). Each throws FileError
// ("SOURCE:LINE: reason") on: an empty input, a missing required column, a short line, a
// non-numeric or non-finite number, a value out of its range (a frame rate outside 1-1000 Hz, a
// bounding box side not in (0, 100] m, a coordinate beyond 100 km, a speed or acceleration beyond
// 1000, a driving direction other than 1 or 2, an unknown class), markings not increasing, a
// duplicate id or (id, frame). Rows out of (id, frame) order are sorted.
HighDRecordingMeta ParseHighDRecordingMeta(std::string_view text, std::string_view source);
std::vector<HighDTrackMeta> ParseHighDTracksMeta(std::string_view text, std::string_view source);
std::vector<HighDTrackRow> ParseHighDTracks(std::string_view text, std::string_view source);

// Whether a file's first line is a highD tracks header (has frame, id, x, y, xVelocity and
// yVelocity columns): how LoadRecordings tells highD from NGSIM.
bool IsHighDTracksHeader(std::string_view first_line);

// The meta files of a tracks file: ".../NN_tracks.csv[.gz]" -> ".../NN_recordingMeta.csv" and
// ".../NN_tracksMeta.csv". Throws InputError for a name that does not end in "_tracks.csv" or
// "_tracks.csv.gz".
std::string HighDRecordingMetaPath(const std::string& tracks_path);
std::string HighDTracksMetaPath(const std::string& tracks_path);

// Reads a tracks file (plain or gzip) and the two meta files beside it, and checks that they
// agree (every row's id is in tracksMeta, its frames within the vehicle's initial and final
// frame). Throws FileError naming the file that cannot be read or is inconsistent.
HighDTable ReadHighD(const std::string& tracks_path);

// Writes `table` as a release recording: the tracks file at `tracks_path` (plain CSV, which must
// be named NN_tracks.csv) and the two meta files beside it, every number with the release's two
// decimals (the neighbour and headway columns, derived data, are not written). What is on that
// 0.01 grid reads back bit for bit: ReadHighD(tracks_path) gives `table` again (rows and meta as
// documented above; a location_id of -1 leaves the column out). Other values are written rounded.
// Throws InputError for another name, std::invalid_argument for a frame rate outside 1-1000 Hz,
// FileError naming a file that cannot be written.
void WriteHighD(const HighDTable& table, const std::string& tracks_path);

// The recordings of a table: one per driving direction that has vehicles (direction 1 first),
// in the road frame and at the 10 Hz described above. Recording::location is "highd-L" (L the
// locationId; "highd" without one, "highd-sim" for kGeneratedHighDLocationId), Recording::rows
// counts the file rows of that direction. Throws InputError for a table without rows or a
// direction with vehicles but no lane markings.
std::vector<Recording> BuildHighDRecordings(const HighDTable& table);

}  // namespace mpdm
