#include "mpdm/prediction/dataset.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <sstream>
#include <stdexcept>
#include <tuple>
#include <type_traits>

#include "mpdm/common/error.h"
#include "mpdm/common/units.h"
#include "scene_batch.h"

namespace mpdm {
namespace {

constexpr int kLcSamples = 80;         // TTLC 8.0 .. 0.1 s
constexpr int kPredictionWindow = 40;  // TTLC <= 4 s
constexpr int kLkLead = 20;            // LK samples start 2 s into the stretch

// The event rules of a recording's dataset (frames at 10 Hz); highD tracks are too short for
// NGSIM's (../shared/docs/behavior-evaluation.md "highD recordings").
struct EventRules {
  int lc_before;   // track needed before an LC event's crossing
  int lc_after;    // ... and after it
  int lk_stretch;  // shortest stretch without crossing that makes an LK event
  bool highd;
};
constexpr EventRules kNgsimRules{kLcSamples, 20, 120, false};
// 2 s history + the whole 4 s LC-labelled window before, 1 s after; 10 s LK stretches.
constexpr EventRules kHighDRules{60, 10, 100, true};
constexpr int kHighDLkFuture = 40;  // highD LK samples keep 4 s of observed future
// Which samples the rules above select, for the cache key. Models store kDatasetProtocolVersion
// (the features a sample has); a change of selection alone leaves trained models valid.
// 2: the highD rules; 3: generated highD-like tracks observed at 5 Hz (common/recording.cc).
constexpr int kSampleRulesRevision = 4;

// A recorded point's road frame. Recordings live on a straight reference line along x
// (recording.h): s = x, d = y and the velocities are already along and across the road, so no
// projection is needed (the world-frame state of a point is forward_sim's StateOf).
ObservedState RecordedFrame(const Road& road, const TrackPoint& p) {
  return Observe(road, p.x, p.y, p.vx, p.vy, p.heading);
}

bool OnMainLane(const Road& road, const TrackPoint& p) { return road.IsMain(p.lane_id); }

// Tracks as short as highD's: highD files, and the generator's imitation of their 420 m section
// (traffic/scenario.h highd-*), whose samples must follow the same rules to be comparable.
bool HighDLike(const Recording& r) {
  return r.format == RecordingFormat::kHighD || r.location == "highd-sim";
}

// Split of every vehicle of a recording: sorted by Vehicle_ID, first 70 % train, next 10 %
// validation, the rest test. A highD recording is one file for both driving directions (two
// Recordings): its vehicles are ranked together.
std::map<std::int64_t, Split> SplitVehicles(std::span<const Recording> all, const Recording& rec,
                                            const DatasetOptions& o) {
  std::set<std::int64_t> ids;
  for (const Recording& other : all) {
    const bool same =
        &other == &rec || (rec.format == RecordingFormat::kHighD &&
                           other.format == RecordingFormat::kHighD && other.source == rec.source);
    if (!same) continue;
    for (const Track& t : other.tracks) ids.insert(t.vehicle_id);
  }
  std::map<std::int64_t, Split> out;
  const double n = static_cast<double>(ids.size());
  std::size_t rank = 0;
  for (const std::int64_t id : ids) {
    Split s = Split::kTest;
    if (o.whole_recording_split) {
      s = o.whole_split;
    } else if (static_cast<double>(rank) < o.train_fraction * n) {
      s = Split::kTrain;
    } else if (static_cast<double>(rank) < (o.train_fraction + o.validation_fraction) * n) {
      s = Split::kValidation;
    }
    out[id] = s;
    ++rank;
  }
  return out;
}

// Vehicles present at each frame of a recording, with what neighbour selection needs.
struct FrameIndex {
  std::int32_t first_frame = 0;
  std::vector<std::vector<std::int32_t>> tracks;  // per frame offset: track indices
  const std::vector<std::int32_t>& At(std::int32_t frame) const {
    return tracks[static_cast<std::size_t>(frame - first_frame)];
  }
};

FrameIndex IndexFrames(const Recording& rec) {
  FrameIndex idx;
  idx.first_frame = rec.first_frame;
  idx.tracks.resize(static_cast<std::size_t>(rec.last_frame - rec.first_frame + 1));
  for (std::size_t t = 0; t < rec.tracks.size(); ++t) {
    for (const TrackPoint& p : rec.tracks[t].points) {
      idx.tracks[static_cast<std::size_t>(p.frame - idx.first_frame)].push_back(
          static_cast<std::int32_t>(t));
    }
  }
  return idx;
}

bool CompleteAt(const Track& t, std::int32_t frame) {
  return frame - (kHistoryFrames - 1) >= t.first_frame() && frame <= t.last_frame();
}

// Fills neighbours and the social-pooling grid of the samples [begin, end) that share a frame.
void FillContext(const Recording& rec, const FrameIndex& index, std::vector<BehaviorSample>& s,
                 std::size_t begin, std::size_t end) {
  const std::int32_t frame = s[begin].frame;
  const std::vector<std::int32_t>& present = index.At(frame);
  std::vector<NeighborCandidate> candidates;
  candidates.reserve(present.size());
  for (const std::int32_t t : present) {
    const Track& tr = rec.tracks[static_cast<std::size_t>(t)];
    const TrackPoint& p = *tr.At(frame);
    candidates.push_back({p.x, p.lane_id, CompleteAt(tr, frame)});
  }
  for (std::size_t i = begin; i < end; ++i) {
    BehaviorSample& sample = s[i];
    const auto me = static_cast<std::size_t>(
        std::find(present.begin(), present.end(), static_cast<std::int32_t>(sample.track)) -
        present.begin());
    const std::array<int, kNeighbors> nb = SelectNeighbors(candidates, me, rec.road);
    for (int k = 0; k < kNeighbors; ++k) {
      sample.neighbor[static_cast<std::size_t>(k)] =
          nb[static_cast<std::size_t>(k)] < 0 ? -1 : present[static_cast<std::size_t>(nb[k])];
    }
    const std::array<int, kGridSlots> grid = SelectGridOccupants(candidates, me, rec.road);
    for (int g = 0; g < kGridSlots; ++g) {
      sample.grid[static_cast<std::size_t>(g)] =
          grid[static_cast<std::size_t>(g)] < 0 ? -1 : present[static_cast<std::size_t>(grid[g])];
    }
  }
}

std::uint64_t Fnv1a(const char* data, std::size_t n, std::uint64_t h = 1469598103934665603ull) {
  for (std::size_t i = 0; i < n; ++i) {
    h ^= static_cast<unsigned char>(data[i]);
    h *= 1099511628211ull;
  }
  return h;
}

template <typename T>
void WritePod(std::ostream& out, const std::vector<T>& v) {
  const std::uint64_t n = v.size();
  out.write(reinterpret_cast<const char*>(&n), sizeof n);
  out.write(reinterpret_cast<const char*>(v.data()), static_cast<std::streamsize>(n * sizeof(T)));
}

template <typename T>
std::vector<T> ReadPod(std::istream& in, const std::string& path, std::uint64_t max_bytes) {
  std::uint64_t n = 0;
  in.read(reinterpret_cast<char*>(&n), sizeof n);
  if (!in || n * sizeof(T) > max_bytes) throw FileError(path, 0, "corrupt dataset cache");
  std::vector<T> v(n);
  in.read(reinterpret_cast<char*>(v.data()), static_cast<std::streamsize>(n * sizeof(T)));
  if (!in) throw FileError(path, 0, "truncated dataset cache");
  return v;
}

constexpr char kCacheMagic[8] = {'M', 'P', 'D', 'M', 'D', 'S', 'E', 'T'};

}  // namespace

const char* ToString(Behavior b) {
  switch (b) {
    case Behavior::kLaneKeep:
      return "LK";
    case Behavior::kLeft:
      return "LCL";
    case Behavior::kRight:
      return "LCR";
  }
  return "?";
}

const char* ToString(Split s) {
  switch (s) {
    case Split::kTrain:
      return "train";
    case Split::kValidation:
      return "validation";
    case Split::kTest:
      return "test";
  }
  return "?";
}

const char* ToString(VirtualNeighbors rule) {
  return rule == VirtualNeighbors::kMean ? "mean" : "shifted_target";
}

VirtualNeighbors ParseVirtualNeighbors(std::string_view name) {
  if (name == "shifted_target") return VirtualNeighbors::kShiftedTarget;
  if (name == "mean") return VirtualNeighbors::kMean;
  throw std::invalid_argument("virtual_neighbors: '" + std::string(name) +
                              "' is not shifted_target or mean");
}

FeatureNormalization FeatureNormalization::Identity() {
  FeatureNormalization n;
  n.maneuver_std.fill(1.0f);
  n.connection_std.fill(1.0f);
  n.area_std.fill(1.0f);
  return n;
}

BehaviorDataset BehaviorDataset::Build(std::vector<Recording> recordings,
                                       const DatasetOptions& options) {
  MPDM_CHECK_ARGUMENT(options.train_fraction >= 0 && options.validation_fraction >= 0 &&
                          options.train_fraction + options.validation_fraction <= 1,
                      "train_fraction", "fractions must be in [0, 1] and sum to at most 1");
  BehaviorDataset ds;
  ds.recordings_ = std::move(recordings);
  for (std::uint32_t r = 0; r < ds.recordings_.size(); ++r) {
    const Recording& rec = ds.recordings_[r];
    if (rec.tracks.empty()) continue;
    const std::map<std::int64_t, Split> split = SplitVehicles(ds.recordings_, rec, options);
    const EventRules& rules = HighDLike(rec) ? kHighDRules : kNgsimRules;
    // Every crossing (ramps included) bounds the LK stretches; main-lane ones make LC events.
    std::vector<std::vector<LaneCrossing>> crossings(rec.tracks.size());
    for (const LaneCrossing& c : FindLaneCrossings(rec, false, options.recording)) {
      crossings[c.track].push_back(c);
    }
    const std::size_t first_sample = ds.samples_.size();
    for (std::uint32_t ti = 0; ti < rec.tracks.size(); ++ti) {
      const Track& tr = rec.tracks[ti];
      const Split sp = split.at(tr.vehicle_id);
      const auto& cs = crossings[ti];
      const auto add_sample = [&](std::int32_t t, std::uint32_t event, Behavior label, float ttlc) {
        if (!CompleteAt(tr, t) || !OnMainLane(rec.road, *tr.At(t))) return;
        BehaviorSample s;
        s.recording = r;
        s.track = ti;
        s.frame = t;
        s.event = event;
        s.label = label;
        s.ttlc = ttlc;
        s.split = sp;
        ds.samples_.push_back(s);
      };
      // LC events. lc_first[k]: the first sample of crossing k's event (none: its frame).
      std::vector<std::int32_t> lc_first(cs.size());
      for (std::size_t k = 0; k < cs.size(); ++k) {
        const LaneCrossing& c = cs[k];
        lc_first[k] = c.frame;
        if (!rec.road.IsMain(c.from_lane) || !rec.road.IsMain(c.to_lane)) continue;
        if (c.frame - tr.first_frame() < rules.lc_before ||
            tr.last_frame() - c.frame < rules.lc_after) {
          continue;
        }
        const auto event = static_cast<std::uint32_t>(ds.events_.size());
        ds.events_.push_back({r, ti, tr.vehicle_id, EventType::kLaneChange,
                              c.left() ? Behavior::kLeft : Behavior::kRight, c.frame, sp});
        // A frame before an earlier crossing belongs to that crossing's event, not this one.
        const std::int32_t previous = k > 0 ? cs[k - 1].frame : tr.first_frame() - 1;
        // highD: from TTLC = min(8 s, track before the crossing - 2 s).
        const std::int32_t earliest =
            rules.highd ? tr.first_frame() + kHistoryFrames : tr.first_frame() - 1;
        const std::int32_t start = std::max({c.frame - kLcSamples, previous, earliest});
        lc_first[k] = start;
        for (std::int32_t t = start; t < c.frame; ++t) {
          const int ttlc_frames = c.frame - t;
          const Behavior label = ttlc_frames <= kPredictionWindow
                                     ? (c.left() ? Behavior::kLeft : Behavior::kRight)
                                     : Behavior::kLaneKeep;
          add_sample(t, event, label, static_cast<float>(ttlc_frames * kFrameSeconds));
        }
      }
      // highD: frames where the centre passes a dividing line at all (held or not). The
      // crossings above need the new lane held 1 s, which a change in a track's last second never
      // is; an LK sample must still not see one in its 4 s of future.
      std::vector<std::int32_t> passages;
      if (rules.highd) {
        for (std::size_t p = 1; p < tr.points.size(); ++p) {
          if (tr.points[p].lane_id != tr.points[p - 1].lane_id)
            passages.push_back(tr.points[p].frame);
        }
      }
      // LK events: one window per stretch without crossing.
      std::int32_t stretch_begin = tr.first_frame();
      for (std::size_t k = 0; k <= cs.size(); ++k) {
        const bool ends_in_crossing = k < cs.size();
        const std::int32_t stretch_end = ends_in_crossing ? cs[k].frame : tr.last_frame() + 1;
        const std::int32_t window = stretch_begin + kLkLead;
        // Last sample: NGSIM, the 80th, leaving 8 s to a crossing that ends the stretch; highD,
        // at most the 80th, with 4 s of observed future, and before the samples of an LC event
        // that ends the stretch (choice: no frame is both an LK and an LC sample).
        std::int32_t last = window + kLcSamples - 1;
        bool fits = last + 1 + (ends_in_crossing ? kLcSamples : 0) <= stretch_end;
        if (rules.highd) {
          last = std::min(last, stretch_end - kHighDLkFuture - 1);
          if (ends_in_crossing) last = std::min(last, lc_first[k] - 1);
          const auto next = std::upper_bound(passages.begin(), passages.end(), window);
          if (next != passages.end()) last = std::min(last, *next - kHighDLkFuture - 1);
          fits = last >= window;
        }
        if (stretch_end - stretch_begin >= rules.lk_stretch && fits) {
          const auto event = static_cast<std::uint32_t>(ds.events_.size());
          ds.events_.push_back(
              {r, ti, tr.vehicle_id, EventType::kLaneKeep, Behavior::kLaneKeep, last, sp});
          for (std::int32_t t = window; t <= last; ++t) {
            add_sample(t, event, Behavior::kLaneKeep, std::numeric_limits<float>::infinity());
          }
        }
        if (ends_in_crossing) stretch_begin = cs[k].frame;
      }
    }
    // Neighbours and grids, frame by frame.
    const FrameIndex index = IndexFrames(rec);
    std::sort(ds.samples_.begin() + static_cast<std::ptrdiff_t>(first_sample), ds.samples_.end(),
              [](const BehaviorSample& a, const BehaviorSample& b) {
                return a.frame != b.frame ? a.frame < b.frame : a.track < b.track;
              });
    for (std::size_t i = first_sample; i < ds.samples_.size();) {
      std::size_t j = i;
      while (j < ds.samples_.size() && ds.samples_[j].frame == ds.samples_[i].frame) ++j;
      FillContext(rec, index, ds.samples_, i, j);
      i = j;
    }
  }
  // A stable order: by recording, event, frame.
  std::sort(ds.samples_.begin(), ds.samples_.end(),
            [](const BehaviorSample& a, const BehaviorSample& b) {
              return a.event != b.event ? a.event < b.event : a.frame < b.frame;
            });
  return ds;
}

std::vector<std::size_t> BehaviorDataset::SamplesOf(Split split) const {
  std::vector<std::size_t> out;
  for (std::size_t i = 0; i < samples_.size(); ++i) {
    if (samples_[i].split == split) out.push_back(i);
  }
  return out;
}

const Track& BehaviorDataset::CheckedTrack(std::uint32_t recording, std::int32_t track) const {
  MPDM_CHECK_ARGUMENT(recording < recordings_.size(), "recording", "index out of range");
  const Recording& rec = recordings_[recording];
  MPDM_CHECK_ARGUMENT(track >= 0 && static_cast<std::size_t>(track) < rec.tracks.size(), "track",
                      "index out of range");
  return rec.tracks[static_cast<std::size_t>(track)];
}

VehicleHistory BehaviorDataset::History(std::uint32_t recording, std::int32_t track,
                                        std::int32_t frame) const {
  const Track& tr = CheckedTrack(recording, track);
  const Road& road = recordings_[recording].road;
  VehicleHistory h;
  h.id = tr.vehicle_id;
  h.length = tr.length;
  for (std::int32_t f = std::max(tr.first_frame(), frame - (kHistoryFrames - 1));
       f <= std::min(frame, tr.last_frame()); ++f) {
    h.states.push_back(RecordedFrame(road, *tr.At(f)));
  }
  return h;
}

ObservedState BehaviorDataset::StateAt(std::uint32_t recording, std::int32_t track,
                                       std::int32_t frame) const {
  const TrackPoint* p = CheckedTrack(recording, track).At(frame);
  MPDM_CHECK_ARGUMENT(p != nullptr, "frame", "not covered by the track");
  return RecordedFrame(recordings_[recording].road, *p);
}

void BehaviorDataset::Gather(std::span<const std::size_t> ids, const FeatureNormalization& norm,
                             BehaviorBatch& batch, bool with_grid) const {
  // Rows: one per distinct (recording, track, frame), plus one per virtual neighbour.
  using Key = std::tuple<std::uint32_t, std::int32_t, std::int32_t>;
  SceneBatchBuilder<Key> builder(batch, norm, static_cast<int>(ids.size()), with_grid);
  const auto history_of = [this](const Key& k) {
    return History(std::get<0>(k), std::get<1>(k), std::get<2>(k));
  };
  for (std::size_t i = 0; i < ids.size(); ++i) {
    const BehaviorSample& s = samples_.at(ids[i]);
    const auto keys = [&s](const auto& tracks) {
      std::array<std::optional<Key>, std::tuple_size_v<std::decay_t<decltype(tracks)>>> out;
      for (std::size_t k = 0; k < tracks.size(); ++k) {
        if (tracks[k] >= 0) out[k] = Key{s.recording, tracks[k], s.frame};
      }
      return out;
    };
    builder.AddTarget(static_cast<int>(i), recordings_[s.recording].road,
                      Key{s.recording, static_cast<std::int32_t>(s.track), s.frame},
                      keys(s.neighbor), keys(s.grid), static_cast<int>(s.label), history_of);
  }
  builder.Finish();
}

FeatureNormalization BehaviorDataset::ComputeNormalization() const {
  // At most ~10,000 training samples, evenly spaced, in one gather (~100 MB): the statistics
  // do not need more.
  std::vector<std::size_t> train = SamplesOf(Split::kTrain);
  if (train.empty()) return FeatureNormalization::Identity();
  const std::size_t stride = std::max<std::size_t>(1, train.size() / 10000);
  std::vector<std::size_t> picked;
  for (std::size_t i = 0; i < train.size(); i += stride) picked.push_back(train[i]);
  BehaviorBatch batch;
  FeatureNormalization out = FeatureNormalization::Identity();
  const auto stats = [](const RowMatrixF& m, int width, float* mean, float* sd) {
    // Columns repeat every `width` (frames of the maneuver history).
    std::vector<double> sum(static_cast<std::size_t>(width), 0.0), sq(sum);
    double n = 0;
    for (Eigen::Index r = 0; r < m.rows(); ++r) {
      for (Eigen::Index c = 0; c < m.cols(); ++c) {
        const double v = m(r, c);
        sum[static_cast<std::size_t>(c % width)] += v;
        sq[static_cast<std::size_t>(c % width)] += v * v;
      }
      n += static_cast<double>(m.cols() / width);
    }
    for (int k = 0; k < width; ++k) {
      const double mu = n > 0 ? sum[static_cast<std::size_t>(k)] / n : 0.0;
      const double var = n > 0 ? sq[static_cast<std::size_t>(k)] / n - mu * mu : 1.0;
      mean[k] = static_cast<float>(mu);
      sd[k] = static_cast<float>(std::sqrt(std::max(var, 1e-8)));
    }
  };
  Gather(picked, FeatureNormalization::Identity(), batch);
  stats(batch.maneuver, kManeuverFeatures, out.maneuver_mean.data(), out.maneuver_std.data());
  stats(batch.connection, kConnectionFeatures, out.connection_mean.data(),
        out.connection_std.data());
  stats(batch.areas, kAreaFeatures, out.area_mean.data(), out.area_std.data());
  return out;
}

void BehaviorDataset::Save(const std::string& path, const std::string& key) const {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw FileError(path, 0, "cannot write dataset cache");
  out.write(kCacheMagic, sizeof kCacheMagic);
  const std::int32_t version = kDatasetProtocolVersion;
  out.write(reinterpret_cast<const char*>(&version), sizeof version);
  const std::uint64_t key_size = key.size();
  out.write(reinterpret_cast<const char*>(&key_size), sizeof key_size);
  out.write(key.data(), static_cast<std::streamsize>(key.size()));
  WritePod(out, events_);
  WritePod(out, samples_);
  out.write(kCacheMagic, sizeof kCacheMagic);
  if (!out) throw FileError(path, 0, "cannot write dataset cache");
}

BehaviorDataset BehaviorDataset::Load(const std::string& path, const std::string& key,
                                      std::vector<Recording> recordings) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw FileError(path, 0, "cannot open dataset cache");
  in.seekg(0, std::ios::end);
  const auto size = static_cast<std::uint64_t>(in.tellg());
  in.seekg(0);
  char magic[sizeof kCacheMagic];
  std::int32_t version = 0;
  std::uint64_t key_size = 0;
  in.read(magic, sizeof magic);
  in.read(reinterpret_cast<char*>(&version), sizeof version);
  in.read(reinterpret_cast<char*>(&key_size), sizeof key_size);
  if (!in || std::memcmp(magic, kCacheMagic, sizeof magic) != 0) {
    throw FileError(path, 0, "not a dataset cache");
  }
  if (version != kDatasetProtocolVersion) {
    throw FileError(path, 0,
                    "dataset cache of protocol version " + std::to_string(version) + ", expected " +
                        std::to_string(kDatasetProtocolVersion));
  }
  if (key_size > size) throw FileError(path, 0, "corrupt dataset cache");
  std::string stored(key_size, '\0');
  in.read(stored.data(), static_cast<std::streamsize>(key_size));
  if (stored != key) throw FileError(path, 0, "dataset cache built from other inputs");
  BehaviorDataset ds;
  ds.recordings_ = std::move(recordings);
  ds.events_ = ReadPod<BehaviorEvent>(in, path, size);
  ds.samples_ = ReadPod<BehaviorSample>(in, path, size);
  in.read(magic, sizeof magic);
  if (!in || std::memcmp(magic, kCacheMagic, sizeof magic) != 0) {
    throw FileError(path, 0, "truncated dataset cache");
  }
  // Every reference must resolve, so a stale or damaged cache cannot index out of range.
  for (const BehaviorSample& s : ds.samples_) {
    const bool ok = s.recording < ds.recordings_.size() &&
                    s.track < ds.recordings_[s.recording].tracks.size() &&
                    s.event < ds.events_.size();
    if (!ok) throw FileError(path, 0, "dataset cache does not match the recordings");
    for (const std::int32_t t : s.neighbor) {
      if (t >= static_cast<std::int32_t>(ds.recordings_[s.recording].tracks.size())) {
        throw FileError(path, 0, "dataset cache does not match the recordings");
      }
    }
  }
  return ds;
}

std::string DatasetCacheKey(std::span<const std::string> files, const DatasetOptions& options) {
  std::ostringstream key;
  key << "protocol=" << kDatasetProtocolVersion << ";rules=" << kSampleRulesRevision;
  for (const std::string& f : files) {
    std::ifstream in(f, std::ios::binary);
    if (!in) throw FileError(f, 0, "cannot open");
    std::uint64_t h = 1469598103934665603ull, n = 0;
    std::vector<char> buf(1 << 20);
    while (in.read(buf.data(), static_cast<std::streamsize>(buf.size())) || in.gcount() > 0) {
      h = Fnv1a(buf.data(), static_cast<std::size_t>(in.gcount()), h);
      n += static_cast<std::uint64_t>(in.gcount());
    }
    char hex[17];
    std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(h));
    key << ";" << f << ":" << n << ":" << hex;
  }
  const RecordingOptions& r = options.recording;
  key << ";smooth=" << r.smoothing_half_window << ";hold=" << r.min_lane_hold_frames
      << ";margin=" << r.lane_entry_margin_m << ";bin=" << r.lane_bin_m
      << ";len=" << r.default_length_m << ";train=" << options.train_fraction
      << ";val=" << options.validation_fraction << ";whole=" << options.whole_recording_split << ":"
      << static_cast<int>(options.whole_split);
  return key.str();
}

BehaviorDataset LoadDataset(std::span<const std::string> files, const DatasetOptions& options,
                            const std::string& cache_dir, std::FILE* log) {
  std::vector<Recording> recordings;
  for (const std::string& f : files) {
    if (log != nullptr) std::fprintf(log, "dataset: reading %s\n", f.c_str());
    for (Recording& r : LoadRecordings(f, options.recording)) recordings.push_back(std::move(r));
  }
  if (cache_dir.empty()) return BehaviorDataset::Build(std::move(recordings), options);
  const std::string key = DatasetCacheKey(files, options);
  char name[32];
  std::snprintf(name, sizeof name, "dataset-%016llx.bin",
                static_cast<unsigned long long>(Fnv1a(key.data(), key.size())));
  const std::filesystem::path path = std::filesystem::path(cache_dir) / name;
  if (std::filesystem::exists(path)) {
    try {
      BehaviorDataset ds = BehaviorDataset::Load(path.string(), key, recordings);
      if (log != nullptr) std::fprintf(log, "dataset: from cache %s\n", path.c_str());
      return ds;
    } catch (const InputError& e) {
      // A stale or damaged cache is rebuilt, never trusted.
      if (log != nullptr) std::fprintf(log, "dataset: rebuilding (%s)\n", e.what());
    }
  }
  BehaviorDataset ds = BehaviorDataset::Build(std::move(recordings), options);
  std::filesystem::create_directories(cache_dir);
  ds.Save(path.string(), key);
  if (log != nullptr) std::fprintf(log, "dataset: cached in %s\n", path.c_str());
  return ds;
}

}  // namespace mpdm
