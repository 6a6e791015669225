#pragma once
// The behaviour dataset: from recordings to the samples every model trains and is scored on,
// exactly as ../shared/docs/behavior-evaluation.md fixes it.
//
//  Events   LC: a crossing between main lanes with >= 8 s of track before and >= 2 s after;
//           its samples are the 80 frames from TTLC 8.0 s down to 0.1 s.
//           LK: a stretch of >= 12 s without crossing; its samples are the 80 frames of the 8 s
//           window starting 2 s into the stretch. (choice) A stretch that ends in a crossing must
//           leave 8 s after the window, so that no frame is both an LK sample and an LC sample.
//  Labels   LCL / LCR when the first crossing after t is within 4 s (TTLC <= 4), else LK; LK
//           events have TTLC = infinity.
//  Samples  left out when the target's 2 s history is cut or the target is on a ramp lane.
//  Split    per recording, vehicles sorted by Vehicle_ID: first 70 % train, next 10 % validation,
//           last 20 % test; events and samples follow their target vehicle. A highD file is one
//           recording for the split (both of its driving directions ranked together).
//  highD    (Recording::format; tracks are seen for only ~10-20 s) LC: >= 6 s of track before the
//           crossing and >= 1 s after; samples from TTLC = min(8 s, track before - 2 s) to 0.1 s.
//           LK: a stretch of >= 10 s; samples from 2 s into it, at most 80, each with 4 s of
//           observed future in which the centre passes no dividing line (not even one that is
//           not held long enough to be a crossing above), and (choice) ending before the first
//           sample of an LC event that ends the stretch, so that no frame is both an LK and an LC
//           sample.

#include <array>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "mpdm/common/recording.h"
#include "mpdm/prediction/batch.h"
#include "mpdm/prediction/features.h"

namespace mpdm {

// Bumped whenever a change to this file's rules or to features.h would change a sample.
inline constexpr int kDatasetProtocolVersion = 1;

enum class Split : std::uint8_t { kTrain = 0, kValidation = 1, kTest = 2 };
const char* ToString(Split s);
enum class EventType : std::uint8_t { kLaneChange = 0, kLaneKeep = 1 };

struct BehaviorEvent {
  std::uint32_t recording = 0;
  std::uint32_t track = 0;
  std::int64_t vehicle_id = 0;
  EventType type = EventType::kLaneKeep;
  Behavior direction = Behavior::kLaneKeep;  // of the crossing (LC events)
  std::int32_t crossing_frame = 0;           // LC events; the window's last frame for LK
  Split split = Split::kTrain;
};

// A reference to one vehicle at one frame: a track of a recording, or a virtual vehicle.
struct VehicleRef {
  std::int32_t track = -1;  // -1: virtual (its slot says which)
};

struct BehaviorSample {
  std::uint32_t recording = 0;
  std::uint32_t track = 0;  // the target
  std::int32_t frame = 0;   // t, the last observed frame
  std::uint32_t event = 0;
  Behavior label = Behavior::kLaneKeep;
  float ttlc = std::numeric_limits<float>::infinity();  // s; infinity for LK events
  Split split = Split::kTrain;
  std::array<std::int32_t, kNeighbors> neighbor{};           // track index, -1 virtual
  std::array<std::int32_t, kGridLanes * kGridCells> grid{};  // track index, -1 empty
};

// How an empty neighbour slot reaches a network.
//   kShiftedTarget: the protocol's virtual vehicle (VirtualNeighbor, 100 m away at the target's
//     speed), normalised like a real one.
//   kMean: its maneuver and connection features are the training means (zero once normalised),
//     so the slot carries no information; an ablation of the virtual-vehicle rule. SIMP's
//     insertion areas keep the 100 m vehicle either way (an open-ended area needs an end), and
//     the training statistics (ComputeNormalization) are those of the protocol's rule.
enum class VirtualNeighbors { kShiftedTarget, kMean };
const char* ToString(VirtualNeighbors rule);
// Throws std::invalid_argument for anything but "shifted_target" or "mean".
VirtualNeighbors ParseVirtualNeighbors(std::string_view name);

// Mean and standard deviation of each input feature over the training split, applied to every
// batch (and stored with every model, so that inference uses the statistics it was trained on),
// and the rule for empty neighbour slots the model was trained with.
struct FeatureNormalization {
  std::array<float, kManeuverFeatures> maneuver_mean{}, maneuver_std{};
  std::array<float, kConnectionFeatures> connection_mean{}, connection_std{};
  std::array<float, kAreaFeatures> area_mean{}, area_std{};
  VirtualNeighbors virtual_neighbors = VirtualNeighbors::kShiftedTarget;
  // Identity normalisation (mean 0, std 1).
  static FeatureNormalization Identity();
  bool operator==(const FeatureNormalization&) const = default;
};

struct DatasetOptions {
  RecordingOptions recording;
  double train_fraction = 0.7;
  double validation_fraction = 0.1;
  // Take the whole of every recording as one split (for recordings held out whole, e.g. the
  // real US-101 tracks scored with a model trained on generated traffic). Unset: by vehicle.
  bool whole_recording_split = false;
  Split whole_split = Split::kTest;
};

class BehaviorDataset {
 public:
  // Builds events, samples and the split from recordings (each recording's road is its own).
  // The recordings are moved into the dataset (samples refer to their tracks).
  static BehaviorDataset Build(std::vector<Recording> recordings, const DatasetOptions& options);

  const std::vector<Recording>& recordings() const { return recordings_; }
  const std::vector<BehaviorEvent>& events() const { return events_; }
  const std::vector<BehaviorSample>& samples() const { return samples_; }
  // Indices of the samples of one split.
  std::vector<std::size_t> SamplesOf(Split split) const;

  // Statistics over the training samples' targets and neighbours (maneuver and connection
  // features) and insertion areas.
  FeatureNormalization ComputeNormalization() const;

  // Fills `batch` with the given samples, normalised. Vehicles shared by several samples at the
  // same frame are one row. Without `with_grid` the grid cells stay empty and their occupants
  // get no rows (models without social pooling need not encode them).
  void Gather(std::span<const std::size_t> samples, const FeatureNormalization& norm,
              BehaviorBatch& batch, bool with_grid = true) const;

  // The history (ending at `frame`) of a track, in road coordinates; shorter than kHistoryFrames
  // where the track starts later.
  VehicleHistory History(std::uint32_t recording, std::int32_t track, std::int32_t frame) const;
  // The last state of that history alone (the track must cover `frame`; std::invalid_argument
  // otherwise).
  ObservedState StateAt(std::uint32_t recording, std::int32_t track, std::int32_t frame) const;

  // Binary cache (docs/dataset.md) of what Build computed from the recordings: events and
  // samples. Recordings themselves are re-read (the parser does a 15-minute file in about a
  // second; the neighbour search of every sample is what the cache saves). Load throws
  // InputError for a file of another protocol version or key, or a corrupt one; `key`
  // identifies the inputs (DatasetCacheKey).
  void Save(const std::string& path, const std::string& key) const;
  static BehaviorDataset Load(const std::string& path, const std::string& key,
                              std::vector<Recording> recordings);

 private:
  // recordings_[recording].tracks[track], the indices checked (std::invalid_argument).
  const Track& CheckedTrack(std::uint32_t recording, std::int32_t track) const;

  std::vector<Recording> recordings_;
  std::vector<BehaviorEvent> events_;
  std::vector<BehaviorSample> samples_;
};

// Loads the recordings of `files` (every location of each) and builds the dataset, reusing the
// cache in `cache_dir` when it holds one for these inputs ("" disables the cache). Progress
// messages go to `log` when not null.
BehaviorDataset LoadDataset(std::span<const std::string> files, const DatasetOptions& options,
                            const std::string& cache_dir, std::FILE* log = nullptr);

// A key for the cache: the protocol version, each file's size and a 64-bit FNV-1a digest of its
// bytes, and the options that change samples.
std::string DatasetCacheKey(std::span<const std::string> files, const DatasetOptions& options);

}  // namespace mpdm
