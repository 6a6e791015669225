#pragma once
// A recording: the NGSIM table of one location turned into smoothed vehicle tracks in SI units,
// on the road geometry estimated from the data itself.
//
// Road frame: x along the direction of travel (NGSIM Local_Y), y to the LEFT (minus Local_X), in
// metres, origin at the section's left edge and Local_Y = 0 (highD: highd.h). The road's reference
// line is the x axis, so Frenet s = x and d = y on recordings.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "mpdm/common/ngsim.h"
#include "mpdm/common/road.h"

namespace mpdm {

struct TrackPoint {
  std::int32_t frame = 0;
  double x = 0, y = 0;    // vehicle CENTRE (front centre minus half the length), smoothed
  double vx = 0, vy = 0;  // m/s, derivative of the smoothed position
  double ax = 0, ay = 0;  // m/s^2
  double heading = 0;     // rad relative to the road direction
  int lane_id = 0;        // lane containing the centre, from the estimated geometry (0: none)
};

struct Track {
  std::int64_t vehicle_id = 0;
  int segment = 0;  // tracks of one vehicle split where frames jump are segments 0, 1, ...
  double length = 0, width = 0;  // m
  int vehicle_class = 2;
  std::vector<TrackPoint> points;  // consecutive frames, no gaps

  std::int32_t first_frame() const { return points.front().frame; }
  std::int32_t last_frame() const { return points.back().frame; }
  // nullptr when the track does not cover `frame`.
  const TrackPoint* At(std::int32_t frame) const;
};

// A crossing of a dividing line between two adjacent lanes by a vehicle's centre.
struct LaneCrossing {
  std::size_t track = 0;   // index into Recording::tracks
  std::int32_t frame = 0;  // first frame in the new lane
  int from_lane = 0, to_lane = 0;
  bool left() const { return to_lane < from_lane; }  // NGSIM numbers lanes from the left
};

struct RecordingOptions {
  int smoothing_half_window = 7;  // samples each side (0.7 s at 10 Hz)
  double default_length_m = 4.5;  // when v_Length is absent
  double default_width_m = 1.8;   // when v_Width is absent
  double lane_bin_m = 30.0;       // longitudinal resolution of the estimated lane geometry
  // A lane counts as entered only when the centre stays in it this long (frames); shorter visits
  // are measurement noise or in-lane weaving near the line and are not crossings.
  int min_lane_hold_frames = 10;
  // ... and only once the centre is this far past the dividing line (hysteresis): a vehicle
  // driving on a line is not changing lanes every time noise moves it across.
  double lane_entry_margin_m = 0.3;
};

// Which dataset a recording was read from: the behaviour protocol differs (highD tracks are
// short, ../shared/docs/behavior-evaluation.md "highD recordings").
enum class RecordingFormat { kNgsim, kHighD };
const char* ToString(RecordingFormat format);

struct Recording {
  RecordingFormat format = RecordingFormat::kNgsim;
  int driving_direction = 0;      // highD: 1 (upper lanes) or 2 (lower lanes); NGSIM: 0
  double source_frame_rate = 10;  // Hz of the file; tracks are at 10 Hz whatever it was
  std::string source;             // file the table came from
  std::string location;  // "us-101", "i-80", ... (lower case as in NGSIM's Location column)
  Road road{"", Polyline::Straight({0, 0}, 0, 1), {}};
  std::vector<Track> tracks;  // sorted by (vehicle_id, segment)
  std::size_t rows = 0;       // table rows this recording was built from
  std::int32_t first_frame = 0, last_frame = 0;
  bool lane_ids_from_file = false;  // whether the file had Lane_ID (else lanes come from Local_X)

  double duration_s() const;
  std::size_t FrameCount() const;  // distinct frames holding at least one vehicle
};

// Builds one recording per location present in the table (a portal CSV may hold several).
// Throws InputError naming the source for a table no recording can be built from.
std::vector<Recording> BuildRecordings(const NgsimTable& table,
                                       const RecordingOptions& options = {});
// The recordings of a file, NGSIM or highD (highd.h), told apart by the file's header (plain or
// gzip). NGSIM: ReadNgsimFile + BuildRecordings; the location of a file without a Location column
// is guessed from its name ("us101", "i-80", ...), else "unknown". highD: the file is the tracks
// file, ReadHighD + BuildHighDRecordings (one recording per driving direction). Throws FileError
// naming the file that cannot be read or parsed.
std::vector<Recording> LoadRecordings(const std::string& path,
                                      const RecordingOptions& options = {});

// The recording of `recordings` that holds vehicle `id` (a highD file gives one recording per
// driving direction, so a vehicle is looked up, not assumed to be in the first); nullopt when
// none does.
std::optional<std::size_t> FindRecordingOfVehicle(const std::vector<Recording>& recordings,
                                                  std::int64_t id);

// Lane changes: a lane is entered when the centre is lane_entry_margin_m past its dividing line
// and stays entered for min_lane_hold_frames, having held the old lane as long. The crossing's
// frame is the first frame of the centre's last passage over the dividing line before that.
// Only crossings between main lanes when `main_only`.
std::vector<LaneCrossing> FindLaneCrossings(const Recording& recording, bool main_only = true,
                                            const RecordingOptions& options = {});

}  // namespace mpdm
