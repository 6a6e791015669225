// `mpdm dataset stats`: what the behaviour dataset of some recordings holds, in the paper's terms.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>

#include <nlohmann/json.hpp>

#include "command.h"
#include "mpdm/prediction/dataset.h"

namespace mpdm::cli {
namespace {

constexpr double kDriftingLateralSpeed = 0.3;  // m/s

nlohmann::json Stats(const BehaviorDataset& ds) {
  std::array<std::array<int, 3>, 3> events{};  // [split][LCL, LCR, LK]
  for (const BehaviorEvent& e : ds.events()) {
    const int kind = e.type == EventType::kLaneKeep ? 2 : (e.direction == Behavior::kLeft ? 0 : 1);
    ++events[static_cast<int>(e.split)][static_cast<std::size_t>(kind)];
  }
  std::array<std::array<int, kBehaviors>, 3> samples{};  // [split][label]
  std::array<int, 16> ttlc{};                            // LC-event samples per 0.5 s bin
  long slots = 0, virtual_slots = 0;
  for (const BehaviorSample& s : ds.samples()) {
    ++samples[static_cast<int>(s.split)][static_cast<std::size_t>(s.label)];
    if (std::isfinite(s.ttlc)) {
      ++ttlc[static_cast<std::size_t>(
          std::clamp(static_cast<int>((s.ttlc - 1e-4f) / 0.5f), 0, 15))];
    }
    for (const std::int32_t n : s.neighbor) {
      ++slots;
      virtual_slots += n < 0 ? 1 : 0;
    }
  }
  // How much lane keepers move sideways at the prediction frame (LK-event samples): the input a
  // model must not mistake for a lane change, and where datasets differ most (NGSIM's tracking
  // noise against highD's).
  double lk = 0, v_lat_sq = 0, d_centre_sq = 0, drifting = 0;
  for (const BehaviorSample& s : ds.samples()) {
    if (ds.events()[s.event].type != EventType::kLaneKeep) continue;
    const ObservedState last = ds.StateAt(s.recording, static_cast<std::int32_t>(s.track), s.frame);
    lk += 1;
    v_lat_sq += last.v_lat * last.v_lat;
    d_centre_sq += last.d_centre * last.d_centre;
    drifting += std::abs(last.v_lat) > kDriftingLateralSpeed ? 1 : 0;
  }
  const nlohmann::json lane_keepers = {
      {"samples", lk},
      {"rms_lateral_speed_mps", lk > 0 ? std::sqrt(v_lat_sq / lk) : 0.0},
      {"rms_offset_from_lane_centre_m", lk > 0 ? std::sqrt(d_centre_sq / lk) : 0.0},
      {"share_faster_than_0_3_mps", lk > 0 ? drifting / lk : 0.0}};
  nlohmann::json splits = nlohmann::json::object();
  int total_events = 0, lc_events = 0;
  for (const Split sp : {Split::kTrain, Split::kValidation, Split::kTest}) {
    const auto& e = events[static_cast<int>(sp)];
    const auto& n = samples[static_cast<int>(sp)];
    splits[ToString(sp)] = {
        {"events", {{"lc_left", e[0]}, {"lc_right", e[1]}, {"lk", e[2]}}},
        {"samples", {{"LK", n[0]}, {"LCL", n[1]}, {"LCR", n[2]}, {"total", n[0] + n[1] + n[2]}}}};
    total_events += e[0] + e[1] + e[2];
    lc_events += e[0] + e[1];
  }
  nlohmann::json hist = nlohmann::json::array();
  for (int b = 0; b < 16; ++b) {
    hist.push_back({{"ttlc_from_s", 0.5 * b},
                    {"ttlc_to_s", 0.5 * (b + 1)},
                    {"samples", ttlc[static_cast<std::size_t>(b)]}});
  }
  nlohmann::json sources = nlohmann::json::array();
  for (const Recording& r : ds.recordings()) {
    sources.push_back(r.source + " (" + r.location +
                      (r.format == RecordingFormat::kHighD
                           ? ", direction " + std::to_string(r.driving_direction)
                           : std::string()) +
                      ")");
  }
  return {{"recordings", sources},
          {"events", total_events},
          {"lc_events", lc_events},
          {"samples", ds.samples().size()},
          {"splits", splits},
          {"ttlc_histogram", hist},
          {"lane_keepers", lane_keepers},
          {"virtual_neighbor_share",
           slots > 0 ? static_cast<double>(virtual_slots) / static_cast<double>(slots) : 0.0},
          {"protocol_version", kDatasetProtocolVersion},
          {"paper", {{"events", 1669}, {"test_events", 509}, {"test_predictions", 13338}}}};
}

void Print(const nlohmann::json& j) {
  std::printf("recordings:");
  for (const auto& r : j["recordings"]) std::printf(" %s", r.get<std::string>().c_str());
  std::printf(
      "\nevents %d (LC %d), samples %zu; the paper: 1,669 events, 509 for testing, "
      "13,338 test predictions\n\n",
      j["events"].get<int>(), j["lc_events"].get<int>(), j["samples"].get<std::size_t>());
  std::printf("%-11s %8s %8s %8s | %9s %9s %9s %9s\n", "split", "LC-left", "LC-right", "LK", "LK",
              "LCL", "LCR", "samples");
  for (const char* sp : {"train", "validation", "test"}) {
    const auto& s = j["splits"][sp];
    std::printf("%-11s %8d %8d %8d | %9d %9d %9d %9d\n", sp, s["events"]["lc_left"].get<int>(),
                s["events"]["lc_right"].get<int>(), s["events"]["lk"].get<int>(),
                s["samples"]["LK"].get<int>(), s["samples"]["LCL"].get<int>(),
                s["samples"]["LCR"].get<int>(), s["samples"]["total"].get<int>());
  }
  std::printf("\nTTLC of LC-event samples (s):\n");
  int top = 1;
  for (const auto& b : j["ttlc_histogram"]) top = std::max(top, b["samples"].get<int>());
  for (const auto& b : j["ttlc_histogram"]) {
    const int n = b["samples"].get<int>();
    std::printf("  %4.1f-%4.1f %7d %s\n", b["ttlc_from_s"].get<double>(),
                b["ttlc_to_s"].get<double>(), n,
                std::string(static_cast<std::size_t>(40 * n / top), '#').c_str());
  }
  std::printf("\nvirtual neighbours: %.1f %% of the 8 slots\n",
              100.0 * j["virtual_neighbor_share"].get<double>());
  const auto& k = j["lane_keepers"];
  std::printf(
      "lane keepers (LK-event samples, last frame): RMS lateral speed %.3f m/s, RMS offset from "
      "the lane centre %.3f m, %.1f %% faster than 0.3 m/s sideways\n",
      k["rms_lateral_speed_mps"].get<double>(), k["rms_offset_from_lane_centre_m"].get<double>(),
      100.0 * k["share_faster_than_0_3_mps"].get<double>());
}

int RunStats(const ParsedArgs& args) {
  DatasetOptions options;
  if (args.Has("--whole-split")) {
    options.whole_recording_split = true;
    const std::string s = args.Get("--whole-split");
    if (s == "train") {
      options.whole_split = Split::kTrain;
    } else if (s == "validation") {
      options.whole_split = Split::kValidation;
    } else if (s == "test") {
      options.whole_split = Split::kTest;
    } else {
      throw UsageError("option --whole-split: '" + s + "' is not train, validation or test");
    }
  }
  const BehaviorDataset ds = LoadDataset(args.positional(), options, args.Get("--cache"), stderr);
  const nlohmann::json j = Stats(ds);
  if (args.Has("--json")) {
    std::cout << j.dump(2) << "\n";
  } else {
    Print(j);
  }
  return 0;
}

}  // namespace

void RegisterDatasetCommands(Registry& registry) {
  registry.Add(
      {.path = {"dataset", "stats"},
       .summary = "events, samples, splits and TTLC of the behaviour dataset of recordings",
       .description =
           "Builds the behaviour dataset of the RECORDINGs as "
           "../shared/docs/behavior-evaluation.md\n"
           "fixes it (LC and LK events, up to 80 samples each, labels LK/LCL/LCR,\n"
           "vehicle-disjoint 70/10/20 split per recording) and reports it in the paper's\n"
           "terms. NGSIM files and highD tracks files (NN_tracks.csv[.gz], the highD rules\n"
           "of that protocol) can be mixed. Built datasets are cached in --cache (keyed by\n"
           "the files' contents and the protocol version).",
       .positional_name = "RECORDING...",
       .min_positional = 1,
       .max_positional = -1,
       .options = {{.name = "--json", .help = "machine-readable output"},
                   {.name = "--cache",
                    .value_name = "DIR",
                    .help = "dataset cache directory (\"\" disables)",
                    .default_value = "out/cache"},
                   {.name = "--whole-split",
                    .value_name = "SPLIT",
                    .help = "put every recording whole into one split (train|validation|test)"}},
       .run = RunStats});
}

}  // namespace mpdm::cli
