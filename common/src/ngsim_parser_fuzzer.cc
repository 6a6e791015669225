// libFuzzer target for the recording readers, NGSIM and highD: any input must either parse or
// raise InputError (in practice FileError); anything else (another exception, a crash, a
// sanitizer report) is a bug. The input is read as an NGSIM table, as each of the three highD
// files, and, where it parses as a highD tracks file, turned into recordings (road frames and 10 Hz
// resampling) with tracksMeta made from its rows and a frame rate taken from its first byte.
// Two further properties of the NGSIM reader are checked, aborting on a violation:
//  - the parser reads well-formed lines by a fast path and everything else field by field; a
//    vertical tab after every line break (a blank to the parser) sends every line the slow way,
//    and must give the same rows or the same error;
//  - a parsed table, written back, reads again to the same rows.

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>

#include "mpdm/common/error.h"
#include "mpdm/common/highd.h"
#include "mpdm/common/ngsim.h"
#include "mpdm/common/recording.h"

namespace {

struct Outcome {
  std::optional<mpdm::NgsimTable> table;
  std::string error;
};

Outcome Parse(std::string_view text) {
  Outcome out;
  try {
    out.table = mpdm::ParseNgsim(text, "fuzz");
  } catch (const mpdm::InputError& e) {
    out.error = e.what();
  }
  return out;
}

bool SameRows(const mpdm::NgsimTable& a, const mpdm::NgsimTable& b) {
  if (a.rows.size() != b.rows.size() || a.present != b.present) return false;
  for (std::size_t i = 0; i < a.rows.size(); ++i) {
    const mpdm::NgsimRow& x = a.rows[i];
    const mpdm::NgsimRow& y = b.rows[i];
    const bool same =
        x.vehicle_id == y.vehicle_id && x.frame_id == y.frame_id &&
        x.total_frames == y.total_frames && x.global_time_ms == y.global_time_ms &&
        x.local_x == y.local_x && x.local_y == y.local_y && x.global_x == y.global_x &&
        x.global_y == y.global_y && x.length == y.length && x.width == y.width &&
        x.vehicle_class == y.vehicle_class && x.velocity == y.velocity &&
        x.acceleration == y.acceleration && x.lane_id == y.lane_id && x.preceding == y.preceding &&
        x.following == y.following && x.space_headway == y.space_headway &&
        x.time_headway == y.time_headway && x.o_zone == y.o_zone && x.d_zone == y.d_zone &&
        x.int_id == y.int_id && x.section_id == y.section_id && x.direction == y.direction &&
        x.movement == y.movement &&
        a.locations.at(static_cast<std::size_t>(x.location)) ==
            b.locations.at(static_cast<std::size_t>(y.location));
    if (!same) return false;
  }
  return true;
}

void FuzzHighD(std::string_view text, std::uint8_t first_byte) {
  try {
    mpdm::ParseHighDRecordingMeta(text, "fuzz-meta");
  } catch (const mpdm::InputError&) {
  }
  try {
    mpdm::ParseHighDTracksMeta(text, "fuzz-tracks-meta");
  } catch (const mpdm::InputError&) {
  }
  mpdm::HighDTable table;
  try {
    table.rows = mpdm::ParseHighDTracks(text, "fuzz-tracks");
  } catch (const mpdm::InputError&) {
    return;
  }
  table.source = "fuzz-tracks";
  table.meta.frame_rate = 1.0 + first_byte % 30;
  table.meta.upper_lane_markings = {2.0, 6.0, 10.0};
  table.meta.lower_lane_markings = {14.0, 18.0, 22.0};
  for (const mpdm::HighDTrackRow& r : table.rows) {
    if (!table.tracks_meta.empty() && table.tracks_meta.back().id == r.id) {
      table.tracks_meta.back().final_frame = r.frame;
      continue;
    }
    mpdm::HighDTrackMeta m;
    m.id = r.id;
    m.width = r.width;
    m.height = r.height;
    m.initial_frame = m.final_frame = r.frame;
    m.driving_direction = 1 + static_cast<int>(r.id % 2);
    table.tracks_meta.push_back(m);
  }
  try {
    for (const mpdm::Recording& rec : mpdm::BuildHighDRecordings(table)) {
      mpdm::FindLaneCrossings(rec);
    }
  } catch (const mpdm::InputError&) {
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  FuzzHighD(text, size > 0 ? data[0] : 0);
  const Outcome fast = Parse(text);

  std::string padded;
  padded.reserve(size + size / 8 + 1);
  for (char c : text) {
    padded += c;
    if (c == '\n') padded += '\v';
  }
  const Outcome slow = Parse(padded);
  if (fast.table.has_value() != slow.table.has_value() || fast.error != slow.error) std::abort();
  if (!fast.table.has_value()) return 0;
  if (!SameRows(*fast.table, *slow.table)) std::abort();

  // The writer refuses Location values it could not write back (commas, quotes, padding).
  std::ostringstream out;
  try {
    mpdm::WriteNgsimCsv(*fast.table, out);
  } catch (const std::invalid_argument&) {
    return 0;
  }
  const mpdm::NgsimTable again = mpdm::ParseNgsim(out.str(), "fuzz-roundtrip");
  mpdm::NgsimTable expected = *fast.table;
  expected.present.fill(true);  // the writer writes every column
  if (!SameRows(expected, again)) std::abort();
  return 0;
}
