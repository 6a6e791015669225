#pragma once
// Hand-built highway scenes for the planner's tests and benchmark: a straight 3-lane (or wider)
// road along +x, lane 1 leftmost, and a predictor that returns what the test says.

#include <map>
#include <memory>
#include <vector>

#include "mpdm/common/road.h"
#include "mpdm/planner/planner.h"

namespace mpdm::testing {

inline Road StraightRoad(int lanes = 3, double length = 3000.0) {
  SyntheticRoadSpec spec;
  spec.main_lanes = lanes;
  spec.length = length;
  return Road::FromSpec(spec);
}

// A vehicle in `lane` at x = s moving along the road at `speed`, with a 2 s constant-speed
// history.
inline TrackedVehicle OnLane(const Road& road, std::int64_t id, int lane, double s, double speed,
                             int history = 20) {
  TrackedVehicle v;
  v.id = id;
  const double y = road.lane(lane).centre_offset(s);
  for (int k = history - 1; k >= 0; --k) {
    VehicleState st;
    st.x = s - speed * 0.1 * k;
    st.y = y;
    st.speed = speed;
    v.history.push_back(st);
  }
  return v;
}

// Returns fixed likelihoods per id (lane keep for ids it does not know).
class ScriptedPredictor : public BehaviorPredictor {
 public:
  explicit ScriptedPredictor(std::map<std::int64_t, std::array<double, 3>> p = {})
      : p_(std::move(p)) {}
  std::string name() const override { return "scripted"; }
  std::vector<BehaviorLikelihood> Predict(const Road&,
                                          std::span<const VehicleHistory> vehicles) override {
    std::vector<BehaviorLikelihood> out;
    for (const VehicleHistory& h : vehicles) {
      BehaviorLikelihood b;
      b.id = h.id;
      const auto it = p_.find(h.id);
      b.p = it != p_.end() ? it->second : std::array<double, 3>{1.0, 0.0, 0.0};
      out.push_back(b);
    }
    return out;
  }

 private:
  std::map<std::int64_t, std::array<double, 3>> p_;
};

}  // namespace mpdm::testing
