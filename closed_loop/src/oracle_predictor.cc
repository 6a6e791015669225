#include "mpdm/closed_loop/oracle_predictor.h"

#include <algorithm>
#include <cmath>
#include <map>

#include "mpdm/common/error.h"
#include "mpdm/common/units.h"
#include "mpdm/prediction/batch.h"

namespace mpdm {
namespace {

class OraclePredictor : public BehaviorPredictor {
 public:
  OraclePredictor(const Recording& recording, std::vector<LaneCrossing> crossings,
                  std::shared_ptr<const std::int32_t> frame, double horizon_s)
      : recording_(&recording),
        frame_(std::move(frame)),
        horizon_frames_(static_cast<std::int32_t>(std::lround(horizon_s / kFrameSeconds))) {
    CheckArgument(frame_ != nullptr, "MakeOraclePredictor", "frame must not be null");
    CheckArgument(std::isfinite(horizon_s) && horizon_s > 0, "MakeOraclePredictor",
                  "horizon_s must be positive");
    std::sort(crossings.begin(), crossings.end(), [](const LaneCrossing& a, const LaneCrossing& b) {
      return a.track != b.track ? a.track < b.track : a.frame < b.frame;
    });
    for (const LaneCrossing& c : crossings) {
      CheckArgument(c.track < recording.tracks.size(), "MakeOraclePredictor",
                    "crossing of an unknown track");
      by_track_[c.track].push_back(c);
    }
    for (std::size_t i = 0; i < recording.tracks.size(); ++i) {
      tracks_of_[recording.tracks[i].vehicle_id].push_back(i);
    }
  }

  std::string name() const override { return "oracle"; }

  std::vector<BehaviorLikelihood> Predict(const Road& road,
                                          std::span<const VehicleHistory> vehicles) override {
    const std::int32_t now = *frame_;
    std::vector<BehaviorLikelihood> out;
    out.reserve(vehicles.size());
    for (const VehicleHistory& h : vehicles) {
      CheckArgument(!h.states.empty(), "OraclePredictor", "empty history");
      BehaviorLikelihood l;
      l.id = h.id;
      l.p = {1.0, 0.0, 0.0};
      const Behavior next = NextManeuver(h.id, now);
      const ObservedState& s = h.last();
      const bool exists =
          s.lane_id != 0 && (next == Behavior::kLeft    ? road.LeftOf(s.lane_id, s.s).has_value()
                             : next == Behavior::kRight ? road.RightOf(s.lane_id, s.s).has_value()
                                                        : true);
      if (next != Behavior::kLaneKeep && exists) {
        l.p = {0.0, 0.0, 0.0};
        l.p[static_cast<std::size_t>(next)] = 1.0;
      }
      out.push_back(l);
    }
    return out;
  }

 private:
  Behavior NextManeuver(std::int64_t id, std::int32_t now) const {
    const auto tracks = tracks_of_.find(id);
    if (tracks == tracks_of_.end()) return Behavior::kLaneKeep;
    for (const std::size_t t : tracks->second) {
      if (recording_->tracks[t].At(now) == nullptr) continue;
      const auto c = by_track_.find(t);
      if (c == by_track_.end()) return Behavior::kLaneKeep;
      for (const LaneCrossing& x : c->second) {
        if (x.frame > now && x.frame <= now + horizon_frames_) {
          return x.left() ? Behavior::kLeft : Behavior::kRight;
        }
      }
      return Behavior::kLaneKeep;
    }
    return Behavior::kLaneKeep;
  }

  const Recording* recording_;
  std::shared_ptr<const std::int32_t> frame_;
  std::int32_t horizon_frames_;
  std::map<std::size_t, std::vector<LaneCrossing>> by_track_;
  std::map<std::int64_t, std::vector<std::size_t>> tracks_of_;
};

}  // namespace

std::unique_ptr<BehaviorPredictor> MakeOraclePredictor(const Recording& recording,
                                                       std::vector<LaneCrossing> crossings,
                                                       std::shared_ptr<const std::int32_t> frame,
                                                       double horizon_s) {
  return std::make_unique<OraclePredictor>(recording, std::move(crossings), std::move(frame),
                                           horizon_s);
}

}  // namespace mpdm
