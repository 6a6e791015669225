#include "mpdm/dds/tracker.h"

#include <cmath>

#include <cstdio>
#include <stdexcept>

#include "mpdm/common/error.h"

namespace mpdm::dds {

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
  if (fresh || track.writer != writer) {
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

TrackedVehicle SceneTracker::ToTracked(const Track& track) const {
  return {.id = track.id, .shape = track.shape, .history = track.states};
}

PlanningInput SceneTracker::Input() const {
  if (!ego_) throw std::logic_error("SceneTracker::Input: no ego state yet");
  PlanningInput input;
  input.stamp = ego_->stamps.back();
  input.ego = ToTracked(*ego_);
  input.vehicles.reserve(vehicles_.size());
  const VehicleState& ego = input.ego.now();
  for (const auto& [id, track] : vehicles_) {
    if (id == ego_->id) continue;
    TrackedVehicle v = ToTracked(track);
    if (std::hypot(v.now().x - ego.x, v.now().y - ego.y) > options_.sensing_range) continue;
    input.vehicles.push_back(std::move(v));
  }
  return input;
}

}  // namespace mpdm::dds
