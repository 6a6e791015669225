#include "scene_io.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "mpdm/common/error.h"
#include "mpdm/common/units.h"
#include "mpdm/forward_sim/recorded_state.h"
#include "mpdm/planner/tracker.h"

namespace mpdm::cli {
namespace {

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

PlanningInput PlanningInputFromRecording(const Recording& recording, std::int32_t frame,
                                         std::int64_t ego_id) {
  SceneTracker tracker(&recording.road);
  std::set<std::int64_t> present;
  bool ego_at_frame = false;
  for (std::int32_t f = frame - kHistoryFrames + 1; f <= frame; ++f) {
    const double stamp = kFrameSeconds * f;
    for (const Track& track : recording.tracks) {
      const TrackPoint* p = track.At(f);
      if (p == nullptr) continue;
      // The lane is left to the planner (from the position): the recording's lane ids are those
      // of the road estimated from it.
      const StateSample sample{.id = track.vehicle_id,
                               .stamp = stamp,
                               .state = StateOf(recording.road, *p),
                               .shape = {track.length, track.width}};
      if (track.vehicle_id == ego_id) {
        tracker.AddEgo(sample, 0, stamp);
        ego_at_frame = ego_at_frame || f == frame;
      } else {
        tracker.AddVehicle(sample, 0, stamp);
        if (f == frame) present.insert(track.vehicle_id);
      }
    }
  }
  if (!ego_at_frame) {
    throw InputError(recording.source + ": vehicle " + std::to_string(ego_id) +
                     " is not present at frame " + std::to_string(frame));
  }
  if (tracker.drops().total() > 0) {
    throw InputError(recording.source + ": frames up to " + std::to_string(frame) +
                     " hold samples the tracker refuses (" + tracker.drops().Summary() + ")");
  }
  for (const Track& track : recording.tracks) {
    if (!present.contains(track.vehicle_id)) tracker.RemoveVehicle(track.vehicle_id);
  }
  return tracker.Input();
}

PlanningScene LoadPlanningScene(const std::string& path) {
  std::ifstream file(path);
  if (!file) throw FileError(path, 0, "cannot open the scene file");
  std::stringstream text;
  text << file.rdbuf();
  return ParsePlanningScene(text.str(), path);
}

PlanningScene ParsePlanningScene(std::string_view text, const std::string& path) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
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

}  // namespace mpdm::cli
