#include "mpdm/calibration/recorded_traffic.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <utility>

#include "mpdm/policies/mobil.h"

#include "mpdm/common/error.h"

namespace mpdm {
namespace {

constexpr double kFrameS = 0.1;  // recordings are at 10 Hz (recording.h)
constexpr double kInf = std::numeric_limits<double>::infinity();

std::int32_t Frames(double seconds) {
  return static_cast<std::int32_t>(std::lround(seconds / kFrameS));
}

}  // namespace

std::vector<std::vector<std::int32_t>> CrossingFramesByTrack(const Recording& rec,
                                                             std::span<const LaneCrossing> cs) {
  std::vector<std::vector<std::int32_t>> out(rec.tracks.size());
  for (const LaneCrossing& c : cs) {
    if (c.track < out.size()) out[c.track].push_back(c.frame);
  }
  return out;
}

bool NearCrossing(const std::vector<std::int32_t>& frames, std::int32_t f, std::int32_t margin) {
  return std::any_of(frames.begin(), frames.end(),
                     [&](std::int32_t c) { return std::abs(f - c) <= margin; });
}

TrafficIndex::TrafficIndex(const Recording& recording) : recording_(&recording) {
  if (recording.tracks.empty()) return;
  const std::int32_t first = recording.first_frame;
  CheckArgument(recording.last_frame >= first, "recording", "last_frame before first_frame");
  frames_.resize(static_cast<std::size_t>(recording.last_frame - first + 1));
  for (std::size_t t = 0; t < recording.tracks.size(); ++t) {
    for (const TrackPoint& p : recording.tracks[t].points) {
      CheckArgument(p.frame >= first && p.frame <= recording.last_frame, "recording",
                    "a track point lies outside [first_frame, last_frame]");
      frames_[static_cast<std::size_t>(p.frame - first)].push_back({t, &p});
    }
  }
  for (std::vector<Vehicle>& f : frames_) {
    std::sort(f.begin(), f.end(), [](const Vehicle& a, const Vehicle& b) {
      return a.point->lane_id != b.point->lane_id ? a.point->lane_id < b.point->lane_id
                                                  : a.point->x < b.point->x;
    });
  }
}

std::span<const TrafficIndex::Vehicle> TrafficIndex::At(std::int32_t frame) const {
  const std::int64_t i = static_cast<std::int64_t>(frame) - recording_->first_frame;
  if (i < 0 || i >= static_cast<std::int64_t>(frames_.size())) return {};
  return frames_[static_cast<std::size_t>(i)];
}

namespace {

// The first vehicle of `all` (sorted by lane, then x) in `lane` at or ahead of x, or the end.
std::span<const TrafficIndex::Vehicle>::iterator FirstAtOrAhead(
    std::span<const TrafficIndex::Vehicle> all, int lane, double x) {
  return std::lower_bound(all.begin(), all.end(), std::pair{lane, x},
                          [](const TrafficIndex::Vehicle& v, const std::pair<int, double>& key) {
                            return v.point->lane_id != key.first ? v.point->lane_id < key.first
                                                                 : v.point->x < key.second;
                          });
}

}  // namespace

std::optional<TrafficIndex::Vehicle> TrafficIndex::Ahead(std::int32_t frame, int lane, double x,
                                                         std::size_t self) const {
  const std::span<const Vehicle> all = At(frame);
  for (auto it = FirstAtOrAhead(all, lane, x); it != all.end() && it->point->lane_id == lane;
       ++it) {
    if (it->track != self) return *it;
  }
  return std::nullopt;
}

std::optional<TrafficIndex::Vehicle> TrafficIndex::Behind(std::int32_t frame, int lane, double x,
                                                          std::size_t self) const {
  const std::span<const Vehicle> all = At(frame);
  auto it = FirstAtOrAhead(all, lane, x);
  while (it != all.begin()) {
    --it;
    if (it->point->lane_id != lane) break;
    if (it->track != self) return *it;
  }
  return std::nullopt;
}

double TrafficIndex::BumperGap(const Vehicle& rear, const Vehicle& front) const {
  const double rear_front = rear.point->x + 0.5 * recording_->tracks[rear.track].length;
  const double front_rear = front.point->x - 0.5 * recording_->tracks[front.track].length;
  return front_rear - rear_front;
}

std::int32_t ActionStart(const Recording& recording, const LaneCrossing& c,
                         double lateral_speed_mps, double max_lookback_s) {
  CheckArgument(c.track < recording.tracks.size(), "crossing.track", "is not a track");
  const Track& t = recording.tracks[c.track];
  const double towards = c.left() ? 1.0 : -1.0;  // y points left
  const std::int32_t lookback = Frames(max_lookback_s);
  std::int32_t start = c.frame;
  while (start > t.first_frame() && c.frame - (start - 1) <= lookback &&
         towards * t.At(start - 1)->vy > lateral_speed_mps) {
    --start;
  }
  return start;
}

// ------------------------------------------------------------------------------------------------

std::vector<CarFollowingEpisode> FollowingEpisodes(const TrafficIndex& index,
                                                   const RecordedFollowingOptions& options) {
  const Recording& rec = index.recording();
  const auto crossings = CrossingFramesByTrack(rec, FindLaneCrossings(rec, /*main_only=*/false));
  const std::int32_t margin = Frames(options.lane_change_margin_s);
  const std::size_t min_samples =
      static_cast<std::size_t>(std::ceil(options.min_duration_s / kFrameS)) + 1;
  std::vector<CarFollowingEpisode> out;
  for (std::size_t ti = 0; ti < rec.tracks.size(); ++ti) {
    const Track& t = rec.tracks[ti];
    CarFollowingEpisode e;
    const auto close = [&] {
      if (e.size() >= min_samples) out.push_back(std::move(e));
      e = CarFollowingEpisode{};
    };
    for (const TrackPoint& p : t.points) {
      const TrafficIndex::Vehicle me{ti, &p};
      const auto lead = NearCrossing(crossings[ti], p.frame, margin)
                            ? std::nullopt
                            : index.Ahead(p.frame, p.lane_id, p.x, ti);
      const double gap = lead ? index.BumperGap(me, *lead) : kInf;
      const std::int64_t lead_id = lead ? rec.tracks[lead->track].vehicle_id : 0;
      if (!lead || !(gap > 0) || gap > options.max_gap_m || p.lane_id == 0) {
        close();
        continue;
      }
      if (e.size() > 0 && e.leader_id != lead_id) close();
      if (e.size() == 0) {
        e.source = rec.source;
        e.follower_id = t.vehicle_id;
        e.leader_id = lead_id;
        e.first_time = p.frame;
        e.dt = kFrameS;
        e.leader_length_m = rec.tracks[lead->track].length;
      }
      e.follower_x.push_back(p.x + 0.5 * t.length);
      e.follower_v.push_back(p.vx);
      e.leader_x.push_back(lead->point->x - 0.5 * rec.tracks[lead->track].length);
      e.leader_v.push_back(lead->point->vx);
    }
    close();
  }
  return out;
}

// ------------------------------------------------------------------------------------------------

std::vector<GapObservation> GapObservations(const TrafficIndex& index,
                                            std::span<const LaneCrossing> crossings,
                                            const GapObservationOptions& options) {
  const Recording& rec = index.recording();
  // Target-lane gaps of the subject at a frame, and who forms them (0: nobody).
  struct Seen {
    GapPair gaps;
    std::int64_t lead = 0, lag = 0;
  };
  const auto seen_at = [&](std::size_t ti, std::int32_t frame, int lane) -> std::optional<Seen> {
    const TrackPoint* p = rec.tracks[ti].At(frame);
    if (p == nullptr || !rec.road.HasLane(lane)) return std::nullopt;
    const TrafficIndex::Vehicle me{ti, p};
    Seen s;
    s.gaps = {kInf, kInf};
    if (const auto lead = index.Ahead(frame, lane, p->x, ti)) {
      s.gaps.lead_m = index.BumperGap(me, *lead);
      s.lead = rec.tracks[lead->track].vehicle_id;
    }
    if (const auto lag = index.Behind(frame, lane, p->x, ti)) {
      s.gaps.lag_m = index.BumperGap(*lag, me);
      s.lag = rec.tracks[lag->track].vehicle_id;
    }
    return s;
  };
  const std::int32_t window = Frames(options.search_window_s);
  std::vector<GapObservation> out;
  for (const LaneCrossing& c : crossings) {
    if (!rec.road.IsMain(c.from_lane) || !rec.road.IsMain(c.to_lane)) continue;
    const std::int32_t start = options.at_crossing ? c.frame
                                                   : ActionStart(rec, c, options.lateral_speed_mps,
                                                                 options.max_lookback_s);
    const auto accepted = seen_at(c.track, start, c.to_lane);
    if (!accepted) continue;
    GapObservation o;
    o.accepted = accepted->gaps;
    const std::int32_t from = std::max(rec.tracks[c.track].first_frame(), start - window);
    for (std::int32_t f = from; f < start; ++f) {
      const auto s = seen_at(c.track, f, c.to_lane);
      if (!s || (s->lead == accepted->lead && s->lag == accepted->lag)) continue;
      o.rejected.push_back(s->gaps);
    }
    out.push_back(std::move(o));
  }
  return out;
}

// ------------------------------------------------------------------------------------------------

std::vector<LaneChoiceObservation> LaneChoiceObservations(const TrafficIndex& index,
                                                          std::span<const LaneCrossing> crossings,
                                                          const LaneChoiceOptions& options,
                                                          int group) {
  CheckArgument(options.decision_interval_s >= kFrameS, "options.decision_interval_s",
                "must be at least one frame");
  const Recording& rec = index.recording();
  const double begin = rec.road.s_begin(), end = rec.road.s_end();
  // Per track: the changes between main lanes as (action start, crossing).
  std::vector<std::vector<std::pair<std::int32_t, const LaneCrossing*>>> changes(rec.tracks.size());
  for (const LaneCrossing& c : crossings) {
    if (c.track >= rec.tracks.size() || !rec.road.IsMain(c.from_lane) ||
        !rec.road.IsMain(c.to_lane)) {
      continue;
    }
    changes[c.track].push_back(
        {ActionStart(rec, c, options.lateral_speed_mps, options.max_lookback_s), &c});
  }
  const std::int32_t step = Frames(options.decision_interval_s);
  const std::int32_t after = Frames(options.after_change_s);
  std::vector<LaneChoiceObservation> out;
  for (std::size_t ti = 0; ti < rec.tracks.size(); ++ti) {
    const Track& t = rec.tracks[ti];
    double top_speed = 0;
    for (const TrackPoint& p : t.points) top_speed = std::max(top_speed, p.vx);
    IdmParams idm = options.idm;
    idm.v0 = std::max(
        t.vehicle_class == 3 ? options.truck_desired_speed_mps : options.car_desired_speed_mps,
        top_speed);
    for (std::int32_t f = t.first_frame(); f <= t.last_frame(); f += step) {
      const TrackPoint* p = t.At(f);
      if (p == nullptr || !rec.road.IsMain(p->lane_id)) continue;
      if (p->x - 0.5 * t.length - options.visible_margin_m < begin ||
          p->x + 0.5 * t.length + options.visible_margin_m > end) {
        continue;
      }
      const LaneCrossing* chosen = nullptr;
      bool changing = false;
      for (const auto& [start, c] : changes[ti]) {
        if (start >= f && start < f + step) chosen = c;
        changing = changing || (f > start && f <= c->frame + after);
      }
      if (changing && chosen == nullptr) continue;
      const TrafficIndex::Vehicle me{ti, p};
      const auto neighbour = [&](const std::optional<TrafficIndex::Vehicle>& n, bool ahead) {
        if (!n) return MobilNeighbor{};
        return MobilNeighbor{.exists = true,
                             .gap = ahead ? index.BumperGap(me, *n) : index.BumperGap(*n, me),
                             .speed = n->point->vx};
      };
      MobilScene scene;
      scene.speed = p->vx;
      scene.length = t.length;
      scene.leader = neighbour(index.Ahead(f, p->lane_id, p->x, ti), true);
      scene.follower = neighbour(index.Behind(f, p->lane_id, p->x, ti), false);
      LaneChoiceObservation o;
      o.truck = t.vehicle_class == 3;
      o.group = group;
      for (const bool left : {true, false}) {
        const std::optional<int> target =
            left ? rec.road.LeftOf(p->lane_id, p->x) : rec.road.RightOf(p->lane_id, p->x);
        if (!target || !rec.road.IsMain(*target)) continue;
        scene.target_leader = neighbour(index.Ahead(f, *target, p->x, ti), true);
        scene.target_follower = neighbour(index.Behind(f, *target, p->x, ti), false);
        const MobilAccelerations a =
            WithBrakingFloor(MobilAccelerationsOf(idm, scene), options.safe_braking);
        if (chosen != nullptr && chosen->to_lane == *target) {
          o.chosen = static_cast<int>(o.options.size());
        }
        o.options.push_back({.to_left = left,
                             .self_gain = a.self_after - a.self_now,
                             .others_gain = (a.new_follower_after - a.new_follower_now) +
                                            (a.old_follower_after - a.old_follower_now)});
      }
      // A change to a lane not adjacent here (the road's lanes shifted) is no choice among these.
      if (chosen != nullptr && o.chosen < 0) continue;
      out.push_back(std::move(o));
    }
  }
  return out;
}

// ------------------------------------------------------------------------------------------------

double LaneKeepingOffsetStep(const Recording& recording) {
  const double rate = recording.source_frame_rate > 0 ? recording.source_frame_rate : 10.0;
  return static_cast<double>(std::max<std::int32_t>(1, Frames(1.0 / rate))) * kFrameS;
}

std::vector<std::vector<double>> LaneKeepingOffsets(const Recording& recording,
                                                    std::span<const LaneCrossing> crossings,
                                                    const WanderOptions& options) {
  const auto cross = CrossingFramesByTrack(recording, crossings);
  const std::int32_t margin = Frames(options.lane_change_margin_s);
  const std::int32_t step = Frames(LaneKeepingOffsetStep(recording));
  const std::size_t min_samples =
      static_cast<std::size_t>(std::ceil(options.min_duration_s / (step * kFrameS))) + 1;
  std::vector<std::vector<double>> out;
  for (std::size_t ti = 0; ti < recording.tracks.size(); ++ti) {
    const Track& t = recording.tracks[ti];
    std::vector<double> series;
    int lane = 0;
    const auto close = [&] {
      if (series.size() >= min_samples) out.push_back(std::move(series));
      series.clear();
    };
    // Sample on the file's own frames: recording frame k is file time (k - 1) * 0.1 s.
    for (std::size_t i = 0; i < t.points.size(); ++i) {
      const TrackPoint& p = t.points[i];
      if ((p.frame - 1) % step != 0) continue;
      const bool keep = p.lane_id != 0 && recording.road.IsMain(p.lane_id) &&
                        p.vx >= options.min_speed_mps && !NearCrossing(cross[ti], p.frame, margin);
      if (!keep || p.lane_id != lane) close();
      lane = p.lane_id;
      if (!keep) continue;
      series.push_back(p.y - recording.road.lane(p.lane_id).centre_offset(p.x));
    }
    close();
  }
  return out;
}

// ------------------------------------------------------------------------------------------------

void AccumulateLaneChangeRates(const TrafficIndex& index, std::span<const LaneCrossing> crossings,
                               LaneChangeRates& rates) {
  CheckArgument(rates.density_edges.size() >= 2 &&
                    std::is_sorted(rates.density_edges.begin(), rates.density_edges.end()),
                "rates.density_edges", "needs at least two increasing edges");
  const Recording& rec = index.recording();
  rates.per_density.resize(rates.density_edges.size() - 1);
  rates.per_class.resize(2);
  std::vector<int> main;
  double lane_km = 0;
  for (const Lane& l : rec.road.lanes()) {
    if (l.kind != LaneKind::kMain) continue;
    main.push_back(l.id);
    lane_km += (l.s_end - l.s_begin) / 1000.0;
  }
  CheckArgument(!main.empty() && lane_km > 0, "recording.road", "needs main lanes");
  const auto lane_slot = [&](int lane) {
    const auto it = std::find(rates.lanes.begin(), rates.lanes.end(), lane);
    if (it != rates.lanes.end()) return static_cast<std::size_t>(it - rates.lanes.begin());
    rates.lanes.push_back(lane);
    rates.per_lane.emplace_back();
    rates.per_lane_class_km.push_back({0.0, 0.0});
    return rates.lanes.size() - 1;
  };
  const auto density_slot = [&](double density) {
    const auto& e = rates.density_edges;
    const auto it = std::upper_bound(e.begin(), e.end(), density);
    const std::ptrdiff_t bin = std::clamp<std::ptrdiff_t>(
        it - e.begin() - 1, 0, static_cast<std::ptrdiff_t>(e.size()) - 2);
    return static_cast<std::size_t>(bin);
  };
  const auto on_main = [&](int lane) {
    return std::find(main.begin(), main.end(), lane) != main.end();
  };
  const auto density_at = [&](std::int32_t frame) {
    std::size_t n = 0;
    for (const TrafficIndex::Vehicle& v : index.At(frame)) n += on_main(v.point->lane_id) ? 1 : 0;
    return static_cast<double>(n) / lane_km;
  };
  std::map<std::int32_t, double> density_of;
  const auto density = [&](std::int32_t frame) {
    auto [it, fresh] = density_of.try_emplace(frame, 0.0);
    if (fresh) it->second = density_at(frame);
    return it->second;
  };
  for (std::size_t ti = 0; ti < rec.tracks.size(); ++ti) {
    const Track& t = rec.tracks[ti];
    const std::size_t cls = t.vehicle_class == 3 ? 1 : 0;
    for (std::size_t i = 1; i < t.points.size(); ++i) {
      const TrackPoint& p = t.points[i];
      if (!on_main(p.lane_id)) continue;
      const double dkm = std::fabs(p.x - t.points[i - 1].x) / 1000.0;
      const std::size_t slot = lane_slot(p.lane_id);
      rates.per_lane[slot].vehicle_km += dkm;
      rates.per_lane_class_km[slot][cls] += dkm;
      rates.per_density[density_slot(density(p.frame))].vehicle_km += dkm;
      rates.per_class[cls].vehicle_km += dkm;
    }
  }
  for (const LaneCrossing& c : crossings) {
    if (!on_main(c.from_lane) || !on_main(c.to_lane)) continue;
    rates.per_lane[lane_slot(c.from_lane)].lane_changes++;
    rates.per_density[density_slot(density(c.frame))].lane_changes++;
    rates.per_class[rec.tracks[c.track].vehicle_class == 3 ? 1 : 0].lane_changes++;
  }
}

}  // namespace mpdm
