// `mpdm recording ...`: inspect NGSIM and highD trajectory files, convert NGSIM ones.
#include <cmath>
#include <cstdio>
#include <iostream>
#include <set>

#include <nlohmann/json.hpp>

#include "command.h"
#include "mpdm/common/ngsim.h"
#include "mpdm/common/recording.h"

namespace mpdm::cli {
namespace {

struct LaneSummary {
  int id;
  LaneKind kind;
  double s_begin, s_end, mean_width, mean_centre;
};

LaneSummary Summarise(const Lane& lane) {
  // Averages over the lane's extent, sampled every metre.
  double w = 0, c = 0;
  int n = 0;
  for (double s = lane.s_begin; s <= lane.s_end; s += 1.0, ++n) {
    w += lane.width(s);
    c += lane.centre_offset(s);
  }
  n = std::max(n, 1);
  return {lane.id, lane.kind, lane.s_begin, lane.s_end, w / n, c / n};
}

nlohmann::json RecordingJson(const Recording& rec) {
  std::set<std::int64_t> vehicles;
  for (const Track& t : rec.tracks) vehicles.insert(t.vehicle_id);
  const std::vector<LaneCrossing> crossings = FindLaneCrossings(rec);
  std::set<std::int64_t> changers;
  int left = 0;
  for (const LaneCrossing& c : crossings) {
    left += c.left() ? 1 : 0;
    changers.insert(rec.tracks[c.track].vehicle_id);
  }
  nlohmann::json lanes = nlohmann::json::array();
  for (const Lane& lane : rec.road.lanes()) {
    const LaneSummary s = Summarise(lane);
    lanes.push_back({{"id", s.id},
                     {"kind", ToString(s.kind)},
                     {"s_begin_m", s.s_begin},
                     {"s_end_m", s.s_end},
                     {"mean_width_m", s.mean_width},
                     {"mean_centre_offset_m", s.mean_centre}});
  }
  const bool highd = rec.format == RecordingFormat::kHighD;
  return {{"source", rec.source},
          {"format", ToString(rec.format)},
          {"location", rec.location},
          {"driving_direction", rec.driving_direction},
          {"source_frame_rate_hz", rec.source_frame_rate},
          {"rows", rec.rows},
          {"vehicles", vehicles.size()},
          {"tracks", rec.tracks.size()},
          {"frames", rec.FrameCount()},
          {"first_frame", rec.first_frame},
          {"last_frame", rec.last_frame},
          {"duration_s", rec.duration_s()},
          {"lanes_from", highd                    ? "lane markings"
                         : rec.lane_ids_from_file ? "Lane_ID"
                                                  : "Local_X"},
          {"lanes", lanes},
          {"lane_changes",
           {{"total", crossings.size()},
            {"left", left},
            {"right", static_cast<int>(crossings.size()) - left},
            {"vehicles", changers.size()}}}};
}

void PrintRecording(const nlohmann::json& j) {
  if (j["format"] == "highD") {
    const int d = j["driving_direction"].get<int>();
    std::printf(
        "%s  (highD, location %s, driving direction %d: %s lanes, %.0f Hz resampled to "
        "10 Hz)\n",
        j["source"].get<std::string>().c_str(), j["location"].get<std::string>().c_str(), d,
        d == 1 ? "upper" : "lower", j["source_frame_rate_hz"].get<double>());
  } else {
    std::printf("%s  (location %s)\n", j["source"].get<std::string>().c_str(),
                j["location"].get<std::string>().c_str());
  }
  std::printf("  rows          %zu\n", j["rows"].get<std::size_t>());
  std::printf("  vehicles      %zu  (%zu tracks)\n", j["vehicles"].get<std::size_t>(),
              j["tracks"].get<std::size_t>());
  std::printf("  frames        %zu  (Frame_ID %d..%d)\n", j["frames"].get<std::size_t>(),
              j["first_frame"].get<int>(), j["last_frame"].get<int>());
  std::printf("  duration      %.1f s\n", j["duration_s"].get<double>());
  std::printf("  lanes         %zu, %s %s\n", j["lanes"].size(),
              j["format"] == "highD" ? "from the" : "estimated from",
              j["lanes_from"].get<std::string>().c_str());
  std::printf("      id  kind        width_m  centre_d_m  s_range_m\n");
  for (const auto& l : j["lanes"]) {
    std::printf("      %-3d %-11s %7.2f  %10.2f  %.0f..%.0f\n", l["id"].get<int>(),
                l["kind"].get<std::string>().c_str(), l["mean_width_m"].get<double>(),
                l["mean_centre_offset_m"].get<double>(), l["s_begin_m"].get<double>(),
                l["s_end_m"].get<double>());
  }
  const auto& lc = j["lane_changes"];
  std::printf("  lane changes  %d between main lanes (left %d, right %d) in %d vehicles\n",
              lc["total"].get<int>(), lc["left"].get<int>(), lc["right"].get<int>(),
              lc["vehicles"].get<int>());
}

int RunInfo(const ParsedArgs& args) {
  nlohmann::json all = nlohmann::json::array();
  for (const std::string& path : args.positional()) {
    for (const Recording& rec : LoadRecordings(path)) all.push_back(RecordingJson(rec));
  }
  if (args.Has("--json")) {
    std::cout << all.dump(2) << "\n";
  } else {
    for (std::size_t i = 0; i < all.size(); ++i) {
      if (i > 0) std::printf("\n");
      PrintRecording(all[i]);
    }
  }
  return 0;
}

int RunConvert(const ParsedArgs& args) {
  const NgsimTable table = ReadNgsimFile(args.positional()[0]);
  WriteNgsimCsvFile(table, args.Get("--out"));
  std::fprintf(stderr, "wrote %zu rows to %s\n", table.rows.size(), args.Get("--out").c_str());
  return 0;
}

}  // namespace

void RegisterRecordingCommands(Registry& registry) {
  registry.Add({.path = {"recording", "info"},
                .summary = "summarise NGSIM or highD trajectory files: counts, lanes, lane changes",
                .description =
                    "Reads each FILE (original NGSIM .txt, the data portal's CSV, a header CSV\n"
                    "with a subset of the columns, or a highD NN_tracks.csv[.gz] with its meta\n"
                    "files beside it; gzip is read either way), one summary per location (NGSIM)\n"
                    "or driving direction (highD): rows, vehicles, frames (10 Hz), duration, the\n"
                    "lanes (estimated from NGSIM data, highD's lane markings), and the lane\n"
                    "changes between main lanes (a centre crossing a dividing line, the new lane\n"
                    "held for at least 1 s).",
                .positional_name = "FILE...",
                .min_positional = 1,
                .max_positional = -1,
                .options = {{.name = "--json", .help = "machine-readable output"}},
                .run = RunInfo});
  registry.Add({.path = {"recording", "convert"},
                .summary = "rewrite an NGSIM file as the portal CSV with all 25 columns",
                .description = "Reads FILE in any of the three forms and writes the portal CSV\n"
                               "form (absent columns get their documented defaults).",
                .positional_name = "FILE",
                .min_positional = 1,
                .max_positional = 1,
                .options = {{.name = "--out", .value_name = "FILE.csv", .help = "output file"}},
                .run = RunConvert});
}

}  // namespace mpdm::cli
