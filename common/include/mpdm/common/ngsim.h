#pragma once
// The NGSIM vehicle trajectory table, read and written exactly, in its native units (feet, ft/s,
// ms). Three forms are read (see ../shared/docs/behavior-evaluation.md):
//   1. the original whitespace-separated .txt files: 18 columns, no header;
//   2. the data portal's CSV: a header with the 18 columns plus O_Zone, D_Zone, Int_ID,
//      Section_ID, Direction, Movement, Location (several sites in one file);
//   3. header CSVs holding a subset of the columns (Vehicle_ID, Frame_ID, Local_X and Local_Y
//      are required; any other known column may be missing).
// Columns that a file lacks are marked absent in NgsimTable::present and hold the defaults
// below; conversion to SI, smoothing and derivation of missing values live in recording.h.

#include <array>
#include <cstdint>
#include <iosfwd>
#include <string>
#include <string_view>
#include <vector>

namespace mpdm {

enum class NgsimColumn : int {
  kVehicleId,
  kFrameId,
  kTotalFrames,
  kGlobalTime,
  kLocalX,
  kLocalY,
  kGlobalX,
  kGlobalY,
  kLength,
  kWidth,
  kClass,
  kVelocity,
  kAcceleration,
  kLaneId,
  kPreceding,
  kFollowing,
  kSpaceHeadway,
  kTimeHeadway,
  // Portal-only columns.
  kOZone,
  kDZone,
  kIntId,
  kSectionId,
  kDirection,
  kMovement,
  kLocation,
  kCount
};
inline constexpr int kNgsimColumnCount = static_cast<int>(NgsimColumn::kCount);
inline constexpr int kNgsimCoreColumnCount = 18;  // the original .txt columns

// The column's name as NGSIM spells it in the portal CSV header ("Vehicle_ID", "v_Vel", ...).
std::string_view NgsimColumnName(NgsimColumn c);

struct NgsimRow {
  std::int64_t vehicle_id = 0;
  std::int64_t frame_id = 0;
  std::int32_t total_frames = 0;
  std::int64_t global_time_ms = 0;
  double local_x = 0, local_y = 0;    // ft: lateral from the left edge; longitudinal, FRONT centre
  double global_x = 0, global_y = 0;  // ft, state plane
  double length = 0, width = 0;       // ft (v_Length, v_Width)
  std::int32_t vehicle_class = 2;     // 1 motorcycle, 2 auto, 3 truck (default 2)
  double velocity = 0;                // ft/s (v_Vel)
  double acceleration = 0;            // ft/s^2 (v_Acc)
  std::int32_t lane_id = 0;           // 0: unknown
  std::int64_t preceding = 0, following = 0;  // 0: none
  double space_headway = 0;                   // ft
  double time_headway = 0;                    // s (NGSIM writes 9999.99 for none)
  std::int32_t o_zone = 0, d_zone = 0, int_id = 0, section_id = 0, direction = 0, movement = 0;
  std::int32_t location = 0;  // index into NgsimTable::locations
};

struct NgsimTable {
  std::string source;                             // file name, for messages
  std::vector<NgsimRow> rows;                     // in file order
  std::vector<std::string> locations;             // distinct Location values ("" when absent)
  std::array<bool, kNgsimColumnCount> present{};  // which columns the file had

  bool Has(NgsimColumn c) const { return present[static_cast<int>(c)]; }
};

struct NgsimReadOptions {
  // Location assumed when the file has no Location column ("" leaves it unknown; recording.h
  // then guesses from the file name).
  std::string default_location;
};

// Parses a whole file held in memory. `source` names it in errors. Throws FileError
// ("SOURCE:LINE: reason") on: an empty input, an unknown header column, a header without the
// required columns, a truncated line, a non-numeric or non-finite field, a duplicate
// (Vehicle_ID, Frame_ID) within one location. Never reads past `text`.
NgsimTable ParseNgsim(std::string_view text, std::string_view source,
                      const NgsimReadOptions& options = {});

// Reads a file (memory mapped; a gzip-compressed file is inflated first). Throws FileError when it
// cannot be opened or inflated, or as ParseNgsim.
NgsimTable ReadNgsimFile(const std::string& path, const NgsimReadOptions& options = {});

// Writes the portal CSV form with a header and all 25 columns, NGSIM's 3 decimals for lengths.
// Round trip: ParseNgsim(WriteNgsimCsv(t)) reproduces every row of t.
void WriteNgsimCsv(const NgsimTable& table, std::ostream& out);
void WriteNgsimCsvFile(const NgsimTable& table, const std::string& path);

}  // namespace mpdm
