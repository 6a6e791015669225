#include "mpdm/planner/tracker.h"

#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "mpdm/common/error.h"

namespace mpdm {
namespace {

bool AllFinite(std::initializer_list<double> values) {
  for (double v : values) {
    if (!std::isfinite(v)) return false;
  }
  return true;
}

}  // namespace

StateSample SampleOf(const World::Vehicle& v, double stamp) {
  return {
      .id = v.id, .stamp = stamp, .state = v.state, .shape = v.shape, .lane_id = v.pose.lane_id};
}

const char* ToString(DropReason reason) {
  switch (reason) {
    case DropReason::kNonFinite:
      return "non_finite";
    case DropReason::kAbsurdSpeed:
      return "absurd_speed";
    case DropReason::kAbsurdAccel:
      return "absurd_accel";
    case DropReason::kAbsurdShape:
      return "absurd_shape";
    case DropReason::kUnknownLane:
      return "unknown_lane";
    case DropReason::kDuplicateStamp:
      return "duplicate_stamp";
    case DropReason::kOutOfOrder:
      return "out_of_order";
    case DropReason::kCount:
      break;
  }
  return "?";
}

long DropCounters::total() const {
  long n = 0;
  for (long c : by_reason) n += c;
  return n;
}

std::string DropCounters::Summary() const {
  std::string out;
  for (int i = 0; i < kDropReasonCount; ++i) {
    if (by_reason[i] == 0) continue;
    if (!out.empty()) out += ' ';
    out += ToString(static_cast<DropReason>(i));
    out += '=' + std::to_string(by_reason[i]);
  }
  return out.empty() ? "none" : out;
}

std::optional<DropReason> CheckSample(const StateSample& s, const Road& road) {
  const VehicleState& v = s.state;
  // StateProblem's rule (finite, speed >= 0, positive shape) written out again here, because each
  // failure is counted under its own reason; plus the stamp and the bounds of the plausible.
  if (!AllFinite({s.stamp, v.x, v.y, v.heading, v.speed, v.accel, v.curvature, s.shape.length,
                  s.shape.width})) {
    return DropReason::kNonFinite;
  }
  if (v.speed < 0 || v.speed > kMaxSpeed) return DropReason::kAbsurdSpeed;
  if (std::abs(v.accel) > kMaxAccel) return DropReason::kAbsurdAccel;
  if (s.shape.length <= 0 || s.shape.length > kMaxSize || s.shape.width <= 0 ||
      s.shape.width > kMaxSize) {
    return DropReason::kAbsurdShape;
  }
  if (s.lane_id != 0 && !road.HasLane(s.lane_id)) return DropReason::kUnknownLane;
  return std::nullopt;
}

void SceneTracker::ChangeRoad(const Road* road) {
  CheckArgument(road != nullptr, "road", "must not be null");
  road_ = road;
  ego_.reset();
  vehicles_.clear();
}

SceneTracker::SceneTracker(const Road* road, TrackerOptions options)
    : road_(road), options_(options) {
  CheckArgument(road != nullptr, "road", "must not be null");
  CheckPositive(options.history_s, "history_s");
  CheckArgument(options.max_history >= 1, "max_history", "must be >= 1");
  CheckPositive(options.forget_after_s, "forget_after_s");
  CheckPositive(options.stale_after_s, "stale_after_s");
  CheckPositive(options.sensing_range, "sensing_range");
}

bool SceneTracker::Accept(Track& track, bool fresh, const StateSample& sample, std::uint64_t writer,
                          double now) {
  if (const auto reason = CheckSample(sample, *road_)) {
    drops_.Count(*reason);
    return false;
  }
  const bool restart = fresh || track.writer != writer;
  if (restart) {
    // A new source (or a restarted one) has its own clock: its stamps are not comparable.
    track = Track();
    track.id = sample.id;
    track.writer = writer;
  } else if (!track.stamps.empty()) {
    const double last = track.stamps.back();
    if (sample.stamp == last) {
      drops_.Count(DropReason::kDuplicateStamp);
      return false;
    }
    if (sample.stamp < last) {
      drops_.Count(DropReason::kOutOfOrder);
      return false;
    }
  }
  track.last_rx = now;
  // Projected near the last position (a hint), as the vehicle moves on.
  const Eigen::Vector2d xy(sample.state.x, sample.state.y);
  track.s = restart ? road_->reference().Project(xy).s : road_->reference().Project(xy, track.s).s;
  track.shape = sample.shape;
  track.stamps.push_back(sample.stamp);
  track.states.push_back(sample.state);
  // Keep the newest states within the window; erase from the front (at most a few at a time).
  std::size_t drop = 0;
  while (track.stamps.size() - drop > static_cast<std::size_t>(options_.max_history) ||
         sample.stamp - track.stamps[drop] > options_.history_s + 1e-9) {
    ++drop;
  }
  track.stamps.erase(track.stamps.begin(), track.stamps.begin() + static_cast<long>(drop));
  track.states.erase(track.states.begin(), track.states.begin() + static_cast<long>(drop));
  ++accepted_;
  return true;
}

bool SceneTracker::AddVehicle(const StateSample& sample, std::uint64_t writer, double now) {
  auto [it, inserted] = vehicles_.try_emplace(sample.id);
  const bool kept = Accept(it->second, inserted, sample, writer, now);
  if (!kept && inserted) vehicles_.erase(it);
  if (kept) {
    vehicles_seen_ = true;
    last_vehicle_rx_ = now;
  }
  return kept;
}

bool SceneTracker::AddEgo(const StateSample& sample, std::uint64_t writer, double now) {
  // A different ego id is a different vehicle: start afresh as for a new writer.
  const bool fresh = !ego_ || ego_->id != sample.id;
  Track candidate = fresh ? Track{} : *ego_;
  if (!Accept(candidate, fresh, sample, writer, now)) return false;
  ego_ = std::move(candidate);
  return true;
}

void SceneTracker::RemoveVehicle(std::int64_t id) { vehicles_.erase(id); }

void SceneTracker::Forget(double now) {
  std::erase_if(vehicles_,
                [&](const auto& kv) { return now - kv.second.last_rx > options_.forget_after_s; });
}

std::optional<std::string> SceneTracker::Staleness(double now) const {
  char text[96];
  if (!ego_) return std::string("no ego state received");
  if (const double age = now - ego_->last_rx; age > options_.stale_after_s) {
    std::snprintf(text, sizeof text, "ego stale: no EgoState for %.2f s", age);
    return std::string(text);
  }
  if (const double age = now - last_vehicle_rx_; vehicles_seen_ && age > options_.stale_after_s) {
    std::snprintf(text, sizeof text, "vehicles stale: no TrackedVehicleState for %.2f s", age);
    return std::string(text);
  }
  return std::nullopt;
}

void SceneTracker::ObserveFrame(const World& world, std::size_t ego, double stamp) {
  CheckArgument(ego < world.size(), "SceneTracker::ObserveFrame", "no vehicle at the ego's index");
  for (std::size_t i = 0; i < world.size(); ++i) {
    const World::Vehicle& v = world.vehicle(i);
    if (i == ego) {
      AddEgo(SampleOf(v, stamp), 0, stamp);
    } else {
      AddVehicle(SampleOf(v, stamp), 0, stamp);
    }
  }
  // Whoever this frame did not refresh has left the world (or sent a sample that was dropped).
  std::erase_if(vehicles_, [&](const auto& kv) { return kv.second.last_rx != stamp; });
}

PlanningInput SceneTracker::Input() const {
  if (!ego_) throw std::logic_error("SceneTracker::Input: no ego state yet");
  PlanningInput input;
  input.stamp = ego_->stamps.back();
  input.ego = {.id = ego_->id, .shape = ego_->shape, .history = ego_->states};
  input.vehicles.reserve(vehicles_.size());
  for (const auto& [id, track] : vehicles_) {
    if (id == ego_->id || std::abs(track.s - ego_->s) > options_.sensing_range) continue;
    input.vehicles.push_back({.id = id, .shape = track.shape, .history = track.states});
  }
  return input;
}

}  // namespace mpdm
