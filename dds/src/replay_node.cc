// ReplayNode: an NGSIM recording played as the state topics.
#include <algorithm>
#include <cmath>
#include <mutex>
#include <set>

#include "mpdm/common/error.h"
#include "mpdm/common/units.h"
#include "mpdm/dds/sources.h"
#include "mpdm/forward_sim/recorded_state.h"
#include "node_base.h"

namespace mpdm::dds {

using internal::Now;

namespace {

// A recorded point as a state sample (the one conversion of forward_sim/recorded_state.h).
StateSample ToSample(const Road& road, const Track& track, const TrackPoint& p, double stamp) {
  return {.id = track.vehicle_id,
          .stamp = stamp,
          .state = StateOf(road, p),
          .shape = {.length = track.length, .width = track.width},
          .lane_id = p.lane_id};
}

}  // namespace

struct ReplayNode::Impl {
  Impl(Recording r, ReplayNodeOptions o)
      : recording(std::move(r)),
        options((CheckPositive(o.rate, "rate"), std::move(o))),
        base(options.node),
        ego_topic(base.participant(), kEgoStateTopic),
        vehicle_topic(base.participant(), kTrackedVehiclesTopic),
        ego_writer(base.participant(), ego_topic, StateQos(options.node.state_deadline_s)),
        vehicle_writer(base.participant(), vehicle_topic, StateQos(options.node.state_deadline_s)),
        road_publisher(base.participant(), recording.road) {
    std::optional<std::pair<std::int32_t, std::int32_t>> ego_span;  // its first and last frame
    for (const Track& t : recording.tracks) {
      if (t.vehicle_id != options.ego_id) continue;
      ego_span = ego_span ? std::pair{std::min(ego_span->first, t.first_frame()),
                                      std::max(ego_span->second, t.last_frame())}
                          : std::pair{t.first_frame(), t.last_frame()};
    }
    if (!ego_span) {
      throw InputError(recording.source + ": no vehicle " + std::to_string(options.ego_id) +
                       " to replay as the ego");
    }
    const auto [ego_first, ego_last] = *ego_span;
    const auto frame_at = [&](double s) {
      return recording.first_frame + static_cast<std::int32_t>(std::lround(s / kFrameSeconds));
    };
    first = options.from_s ? frame_at(*options.from_s) : ego_first;
    last = options.to_s ? frame_at(*options.to_s) : ego_last;
    if (std::max(first, ego_first) > std::min(last, ego_last)) {
      throw InputError(recording.source + ": the replay window holds no frame of ego " +
                       std::to_string(options.ego_id));
    }
  }

  void WriteFrame(std::int32_t frame, double stamp);

  Recording recording;
  ReplayNodeOptions options;
  internal::NodeBase base;
  Topic<mpdm_msgs_EgoState> ego_topic;
  Topic<mpdm_msgs_TrackedVehicleState> vehicle_topic;
  Writer<mpdm_msgs_EgoState> ego_writer;
  Writer<mpdm_msgs_TrackedVehicleState> vehicle_writer;
  internal::RoadPublisher road_publisher;
  std::int32_t first = 0, last = 0;
  std::set<std::int64_t> live;  // vehicles written in the previous frame

  mutable std::mutex mutex;
  ReplayNodeStats stats;
};

void ReplayNode::Impl::WriteFrame(std::int32_t frame, double stamp) {
  std::set<std::int64_t> now_live;
  std::optional<StateSample> ego;
  long vehicles = 0;
  for (const Track& t : recording.tracks) {
    const TrackPoint* p = t.At(frame);
    if (p == nullptr) continue;
    const StateSample s = ToSample(recording.road, t, *p, stamp);
    if (t.vehicle_id == options.ego_id) {
      ego = s;
      continue;
    }
    vehicle_writer.Write(ToTrackedMsg(s));
    now_live.insert(t.vehicle_id);
    ++vehicles;
  }
  // Vehicles that left: dispose, so readers drop them now and no deadline is missed for them.
  for (std::int64_t id : live) {
    if (now_live.count(id) == 0) {
      mpdm_msgs_TrackedVehicleState key{};
      key.vehicle_id = id;
      vehicle_writer.Dispose(key);
    }
  }
  live = std::move(now_live);
  // The ego last: it closes the frame (nodes.h).
  if (ego) ego_writer.Write(ToEgoMsg(*ego));

  const std::lock_guard lock(mutex);
  ++stats.frames;
  stats.vehicle_samples += vehicles;
  stats.ego_samples += ego ? 1 : 0;
  stats.stamp = stamp;
}

ReplayNode::ReplayNode(Recording recording, ReplayNodeOptions options)
    : impl_(std::make_unique<Impl>(std::move(recording), std::move(options))) {}

ReplayNode::~ReplayNode() = default;

void ReplayNode::Run() {
  Impl& m = *impl_;
  const double period = kFrameSeconds / m.options.rate;
  const double window = (m.last - m.first + 1) * kFrameSeconds;
  double next = Now();
  for (long loop = 0; !m.base.stopped(); ++loop) {
    for (std::int32_t frame = m.first; frame <= m.last; ++frame) {
      if (!m.base.SleepUntil(next)) return;
      // Stamps continue across loops so that they keep increasing for the readers.
      m.WriteFrame(frame, (frame - m.recording.first_frame) * kFrameSeconds + loop * window);
      next += period;
      // After a stall (a suspended process), do not burst to catch up.
      next = std::max(next, Now() - period);
      m.base.ReportIncompatibleQos("replay", m.ego_writer, m.vehicle_writer);
      m.base.MaybeLog(Now(), [&] {
        const ReplayNodeStats s = stats();
        return "replay: frame " + std::to_string(frame) + " stamp " + FormatNumber(s.stamp) +
               " s | written vehicles " + std::to_string(s.vehicle_samples) + " ego " +
               std::to_string(s.ego_samples) + " | loop " + std::to_string(loop);
      });
    }
    if (!m.options.loop) break;
    const std::lock_guard lock(m.mutex);
    ++m.stats.loops;
  }
}

void ReplayNode::Stop() { impl_->base.Stop(); }

ReplayNodeStats ReplayNode::stats() const {
  const std::lock_guard lock(impl_->mutex);
  return impl_->stats;
}

}  // namespace mpdm::dds
