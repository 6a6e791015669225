// highD writer: the release's three files with two decimals, the reader's exact inverse for
// values on the release's 0.01 grid.

#include <cerrno>
#include <charconv>
#include <cstring>
#include <fstream>
#include <string>

#include "mpdm/common/error.h"
#include "mpdm/common/highd.h"

namespace mpdm {
namespace {

// Fixed, two decimals: std::to_chars prints the decimal nearest to the double, and from_chars
// reads back the double nearest to that decimal, so a value k / 100.0 survives bit for bit.
void Put(std::string& out, double v) {
  char buf[64];
  const auto [end, ec] = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed, 2);
  if (ec != std::errc()) throw std::invalid_argument("WriteHighD: unprintable number");
  out.append(buf, end);
}
void Put(std::string& out, std::int64_t v) { out += std::to_string(v); }

std::string Markings(const std::vector<double>& m) {
  std::string out;
  for (std::size_t i = 0; i < m.size(); ++i) {
    if (i > 0) out += ';';
    Put(out, m[i]);
  }
  return out;
}

void WriteFile(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  if (!f) throw FileError(path, 0, std::string("cannot open for writing: ") + std::strerror(errno));
  f.write(text.data(), static_cast<std::streamsize>(text.size()));
  f.close();
  if (!f) throw FileError(path, 0, std::string("cannot write: ") + std::strerror(errno));
}

}  // namespace

void WriteHighD(const HighDTable& table, const std::string& tracks_path) {
  if (!tracks_path.ends_with("_tracks.csv")) {
    throw InputError(tracks_path +
                     ": highD recordings are written as NN_tracks.csv (plain CSV; "
                     "the meta files are written beside it)");
  }
  if (!(table.meta.frame_rate >= 1.0 && table.meta.frame_rate <= 1000.0)) {
    throw std::invalid_argument("WriteHighD: frameRate outside 1-1000 Hz");
  }
  const HighDRecordingMeta& m = table.meta;
  // locationId is left out when unknown (-1), as the reader reads a missing column.
  const bool located = m.location_id >= 0;
  std::string meta = std::string("id,frameRate,") + (located ? "locationId," : "") +
                     "speedLimit,duration,numVehicles,numCars,numTrucks,upperLaneMarkings,"
                     "lowerLaneMarkings\n";
  Put(meta, std::int64_t{m.id});
  meta += ',';
  Put(meta, m.frame_rate);
  if (located) {
    meta += ',';
    Put(meta, std::int64_t{m.location_id});
  }
  meta += ',';
  Put(meta, m.speed_limit);
  meta += ',';
  Put(meta, m.duration);
  for (const int n : {m.num_vehicles, m.num_cars, m.num_trucks}) {
    meta += ',';
    Put(meta, std::int64_t{n});
  }
  meta += ',' + Markings(m.upper_lane_markings) + ',' + Markings(m.lower_lane_markings) + '\n';

  std::string tracks_meta =
      "id,width,height,initialFrame,finalFrame,numFrames,class,drivingDirection,numLaneChanges\n";
  for (const HighDTrackMeta& t : table.tracks_meta) {
    Put(tracks_meta, t.id);
    tracks_meta += ',';
    Put(tracks_meta, t.width);
    tracks_meta += ',';
    Put(tracks_meta, t.height);
    for (const std::int64_t n : {t.initial_frame, t.final_frame, t.num_frames}) {
      tracks_meta += ',';
      Put(tracks_meta, n);
    }
    tracks_meta += t.truck ? ",Truck," : ",Car,";
    Put(tracks_meta, std::int64_t{t.driving_direction});
    tracks_meta += ',';
    Put(tracks_meta, std::int64_t{t.num_lane_changes});
    tracks_meta += '\n';
  }

  std::string tracks =
      "frame,id,x,y,width,height,xVelocity,yVelocity,xAcceleration,yAcceleration,laneId\n";
  tracks.reserve(tracks.size() + table.rows.size() * 72);
  for (const HighDTrackRow& r : table.rows) {
    Put(tracks, std::int64_t{r.frame});
    tracks += ',';
    Put(tracks, r.id);
    for (const double v : {r.x, r.y, r.width, r.height, r.vx, r.vy, r.ax, r.ay}) {
      tracks += ',';
      Put(tracks, v);
    }
    tracks += ',';
    Put(tracks, std::int64_t{r.lane_id});
    tracks += '\n';
  }
  // Meta files first: a tracks file is never left without them.
  WriteFile(HighDRecordingMetaPath(tracks_path), meta);
  WriteFile(HighDTracksMetaPath(tracks_path), tracks_meta);
  WriteFile(tracks_path, tracks);
}

}  // namespace mpdm
