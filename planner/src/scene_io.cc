#include "mpdm/planner/scene_io.h"

#include <cmath>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "mpdm/common/error.h"

namespace mpdm {
namespace {

TrackedVehicle FromTrack(const Road& road, const Track& track, std::int32_t frame) {
  TrackedVehicle v;
  v.id = track.vehicle_id;
  v.shape.length = track.length;
  v.shape.width = track.width;
  for (std::int32_t f = frame - kHistoryFrames + 1; f <= frame; ++f) {
    if (const TrackPoint* p = track.At(f)) v.history.push_back(StateOf(road, *p));
  }
  return v;
}

double Number(const nlohmann::json& j, const char* key, double fallback) {
  if (!j.contains(key)) return fallback;
  if (!j.at(key).is_number()) throw InputError(std::string("'") + key + "' must be a number");
  return j.at(key).get<double>();
}

TrackedVehicle VehicleFromJson(const nlohmann::json& j, const std::string& where) {
  if (!j.is_object()) throw InputError(where + ": expected an object");
  TrackedVehicle v;
  if (!j.contains("id") || !j.at("id").is_number_integer()) {
    throw InputError(where + ": 'id' must be an integer");
  }
  v.id = j.at("id").get<std::int64_t>();
  v.shape.length = Number(j, "length", v.shape.length);
  v.shape.width = Number(j, "width", v.shape.width);
  if (!j.contains("history") || !j.at("history").is_array()) {
    throw InputError(where + ": 'history' must be an array of states");
  }
  for (const nlohmann::json& s : j.at("history")) {
    if (!s.is_object()) throw InputError(where + ": each history state must be an object");
    VehicleState st;
    st.x = Number(s, "x", NAN);
    st.y = Number(s, "y", NAN);
    st.heading = Number(s, "heading", 0);
    st.speed = Number(s, "speed", NAN);
    st.accel = Number(s, "accel", 0);
    st.curvature = Number(s, "curvature", 0);
    v.history.push_back(st);
  }
  return v;
}

}  // namespace

VehicleState StateOf(const Road& road, const TrackPoint& p) {
  VehicleState s;
  s.x = p.x;
  s.y = p.y;
  const double speed = std::hypot(p.vx, p.vy);
  s.speed = speed;
  const double s_ref = road.reference().Project({p.x, p.y}).s;
  s.heading = std::remainder(road.reference().HeadingAt(s_ref) + p.heading, 2.0 * M_PI);
  if (speed > 0.5) {
    s.accel = (p.ax * p.vx + p.ay * p.vy) / speed;
    s.curvature = (p.vx * p.ay - p.vy * p.ax) / (speed * speed * speed);
  }
  return s;
}

PlanningInput PlanningInputFromRecording(const Recording& recording, std::int32_t frame,
                                         std::int64_t ego_id) {
  PlanningInput in;
  in.stamp = 0.1 * frame;
  bool found = false;
  for (const Track& track : recording.tracks) {
    if (track.At(frame) == nullptr) continue;
    TrackedVehicle v = FromTrack(recording.road, track, frame);
    if (track.vehicle_id == ego_id) {
      in.ego = std::move(v);
      found = true;
    } else {
      in.vehicles.push_back(std::move(v));
    }
  }
  if (!found) {
    throw InputError(recording.source + ": vehicle " + std::to_string(ego_id) +
                     " is not present at frame " + std::to_string(frame));
  }
  return in;
}

PlanningScene LoadPlanningScene(const std::string& path) {
  std::ifstream file(path);
  if (!file) throw FileError(path, 0, "cannot open the scene file");
  nlohmann::json j;
  try {
    file >> j;
  } catch (const nlohmann::json::exception& e) {
    throw FileError(path, 0, std::string("not valid JSON: ") + e.what());
  }
  try {
    if (!j.is_object()) throw InputError("expected a JSON object");
    PlanningScene scene;
    scene.description = path;
    if (j.contains("recording")) {
      std::filesystem::path rec = j.at("recording").get<std::string>();
      if (rec.is_relative()) rec = std::filesystem::path(path).parent_path() / rec;
      if (!j.contains("frame") || !j.at("ego").is_number_integer()) {
        throw InputError("a recording scene needs integer 'frame' and 'ego'");
      }
      std::vector<Recording> recordings = LoadRecordings(rec.string());
      if (recordings.empty()) throw InputError(rec.string() + ": holds no recording");
      const Recording& source =
          recordings[FindRecordingOfVehicle(recordings, j.at("ego").get<std::int64_t>())
                         .value_or(0)];
      auto road = std::make_shared<Road>(source.road);
      scene.input = PlanningInputFromRecording(source, j.at("frame").get<int>(),
                                               j.at("ego").get<std::int64_t>());
      scene.road = road;
      scene.description = rec.string() + " frame " + std::to_string(j.at("frame").get<int>()) +
                          ", ego " + std::to_string(j.at("ego").get<std::int64_t>());
    } else {
      const nlohmann::json road = j.value("road", nlohmann::json::object());
      SyntheticRoadSpec spec;
      spec.main_lanes = static_cast<int>(Number(road, "main_lanes", spec.main_lanes));
      spec.length = Number(road, "length", spec.length);
      spec.lane_width = Number(road, "lane_width", spec.lane_width);
      spec.curvature = Number(road, "curvature", spec.curvature);
      try {
        scene.road = std::make_shared<Road>(Road::FromSpec(spec));
      } catch (const std::invalid_argument& e) {
        throw InputError(std::string("road: ") + e.what());
      }
      if (!j.contains("ego")) throw InputError("'ego' is missing");
      scene.input.ego = VehicleFromJson(j.at("ego"), "ego");
      for (std::size_t i = 0; i < j.value("vehicles", nlohmann::json::array()).size(); ++i) {
        scene.input.vehicles.push_back(
            VehicleFromJson(j.at("vehicles").at(i), "vehicles[" + std::to_string(i) + "]"));
      }
      scene.input.stamp = Number(j, "stamp", 0.0);
    }
    const nlohmann::json route = j.value("route", nlohmann::json::object());
    scene.input.route.target_lane = static_cast<int>(Number(route, "target_lane", 0));
    scene.input.route.exit_s = Number(route, "exit_s", INFINITY);
    scene.input.desired_speed = Number(j, "desired_speed", scene.input.desired_speed);
    return scene;
  } catch (const nlohmann::json::exception& e) {
    throw FileError(path, 0, e.what());
  } catch (const InputError& e) {
    if (dynamic_cast<const FileError*>(&e) != nullptr) throw;
    throw FileError(path, 0, e.what());
  }
}

nlohmann::json ToJson(const Decision& d) {
  nlohmann::json j;
  j["policy"] = ToString(d.policy);
  j["target_lane"] = d.target_lane;
  j["fallback"] = d.fallback;
  if (d.fallback) j["fallback_reason"] = d.fallback_reason;
  j["no_safe_policy"] = d.no_safe_policy;
  j["scenarios_sampled"] = d.scenarios_sampled;
  j["rollouts"] = d.rollouts;
  j["deadline_hit"] = d.deadline_hit;
  j["planning_ms"] = 1e3 * d.planning_seconds;
  j["prediction_ms"] = 1e3 * d.prediction_seconds;
  j["input_stamp"] = d.input_stamp;
  const auto finite = [](double v) {
    return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json();
  };
  for (const PolicyEvaluation& e : d.evaluations) {
    j["policies"].push_back({{"policy", ToString(e.policy)},
                             {"target_lane", e.target_lane},
                             {"scenarios", e.scenarios},
                             {"expected", e.expected},
                             {"worst", e.worst},
                             {"cvar", e.cvar},
                             {"score", e.score},
                             {"safe", e.safe},
                             {"collision_probability", e.collision_probability},
                             {"at_fault_collision_probability", e.at_fault_collision_probability},
                             {"min_ttc", finite(e.min_ttc)},
                             {"terms",
                              {{"efficiency", e.terms.efficiency},
                               {"safety", e.terms.safety},
                               {"comfort", e.terms.comfort},
                               {"navigation", e.terms.navigation},
                               {"consistency", e.terms.consistency}}}});
  }
  for (const TrajectoryPoint& p : d.trajectory) {
    j["trajectory"].push_back({{"t", p.t},
                               {"x", p.x},
                               {"y", p.y},
                               {"heading", p.heading},
                               {"speed", p.speed},
                               {"accel", p.accel}});
  }
  for (const BehaviorLikelihood& b : d.predictions) {
    j["predictions"].push_back({{"id", b.id},
                                {"p_lk", b.p[0]},
                                {"p_lcl", b.p[1]},
                                {"p_lcr", b.p[2]},
                                {"source", ToString(b.source)}});
  }
  return j;
}

}  // namespace mpdm
