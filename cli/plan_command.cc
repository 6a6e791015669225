// `mpdm plan`: one MPDM planning cycle on a scene, with the per-policy table that explains it.
#include <cstdio>
#include <iostream>

#include <nlohmann/json.hpp>

#include "command.h"
#include "mpdm/common/error.h"
#include "mpdm/common/recording.h"
#include "mpdm/planner/planner.h"
#include "plan_options.h"
#include "scene_io.h"

namespace mpdm::cli {
namespace {

void PrintDecision(const Decision& d, const std::string& scene, const std::string& predictor) {
  std::printf("scene      %s\n", scene.c_str());
  std::printf("predictor  %s\n", predictor.c_str());
  std::printf("decision   %s -> lane %d%s\n", ToString(d.policy).c_str(), d.target_lane,
              d.fallback ? "  [FALLBACK]" : "");
  if (d.fallback) std::printf("           %s\n", d.fallback_reason.c_str());
  if (d.no_safe_policy) {
    std::printf(
        "           no safe policy: every candidate may cause a collision; the least-bad "
        "one is taken\n");
  }
  std::printf("cycle      %.2f ms (prediction %.2f ms), %d scenarios, %d rollouts%s\n",
              1e3 * d.planning_seconds, 1e3 * d.prediction_seconds, d.scenarios_sampled, d.rollouts,
              d.deadline_hit ? ", deadline hit" : "");
  std::printf("\n%-15s %5s %4s %8s %8s %8s %8s  %7s %7s %7s %7s %7s  %6s %8s %6s\n", "policy",
              "lane", "scn", "score", "expected", "worst", "CVaR", "effic", "safety", "comfort",
              "navig", "consist", "P(col)", "P(fault)", "minTTC");
  for (const PolicyEvaluation& e : d.evaluations) {
    std::printf(
        "%-15s %5d %4d %8.3f %8.3f %8.3f %8.3f  %7.3f %7.3f %7.3f %7.3f %7.3f  %6.3f %8.3f "
        "%6.1f%s\n",
        ToString(e.policy).c_str(), e.target_lane, e.scenarios, e.score, e.expected, e.worst,
        e.cvar, e.terms.efficiency, e.terms.safety, e.terms.comfort, e.terms.navigation,
        e.terms.consistency, e.collision_probability, e.at_fault_collision_probability,
        std::isfinite(e.min_ttc) ? e.min_ttc : 99.9,
        e.policy == d.policy && !d.fallback ? "  <- chosen" : (e.safe ? "" : "  unsafe"));
  }
  if (!d.predictions.empty()) {
    std::printf("\n%-8s %6s %6s %6s  %s\n", "vehicle", "P(LK)", "P(LCL)", "P(LCR)", "source");
    for (const BehaviorLikelihood& b : d.predictions) {
      std::printf("%-8lld %6.3f %6.3f %6.3f  %s\n", static_cast<long long>(b.id), b.p[0], b.p[1],
                  b.p[2], ToString(b.source));
    }
  }
}

int RunPlan(const ParsedArgs& args) {
  if (args.Has("--print-config")) {
    std::cout << ToJson(PlannerConfigFromArgs(args)).dump(2) << "\n";
    return 0;
  }
  PlanningScene scene;
  if (args.Has("--scene")) {
    scene = LoadPlanningScene(args.Get("--scene"));
  } else if (args.Has("--recording")) {
    if (!args.Has("--frame") || !args.Has("--ego")) {
      throw UsageError("--recording needs --frame and --ego");
    }
    std::vector<Recording> recordings = LoadRecordings(args.Get("--recording"));
    if (recordings.empty()) throw InputError(args.Get("--recording") + ": holds no recording");
    const Recording& rec =
        recordings[FindRecordingOfVehicle(recordings, args.GetInt("--ego")).value_or(0)];
    scene.input = PlanningInputFromRecording(rec, static_cast<std::int32_t>(args.GetInt("--frame")),
                                             args.GetInt("--ego"));
    scene.road = std::make_shared<Road>(rec.road);
    scene.description =
        args.Get("--recording") + " frame " + args.Get("--frame") + ", ego " + args.Get("--ego");
  } else {
    throw UsageError("give --scene FILE, or --recording FILE --frame N --ego ID");
  }
  if (args.Has("--desired-speed")) scene.input.desired_speed = args.GetDouble("--desired-speed");
  MpdmPlanner planner(PlannerConfigFromArgs(args),
                      LoadBehaviorPredictor(ResolvePredictor(args.Get("--predictor"))));
  planner.Init(scene.road.get());
  const Decision d =
      args.Has("--deadline-ms")
          ? planner.RunOnce(scene.input, Deadline::In(1e-3 * args.GetDouble("--deadline-ms")))
          : planner.RunOnce(scene.input);
  if (args.Has("--json")) {
    nlohmann::json j = ToJson(d);
    j["scene"] = scene.description;
    j["predictor"] = planner.predictor().name();
    std::cout << j.dump(2) << "\n";
  } else {
    PrintDecision(d, scene.description, planner.predictor().name());
  }
  return 0;
}

}  // namespace

void RegisterPlanCommand(Registry& registry) {
  std::vector<OptionSpec> options = {
      {.name = "--scene", .value_name = "FILE.json", .help = "a scene file (docs/planning.md)"},
      {.name = "--recording",
       .value_name = "FILE",
       .help = "an NGSIM file or highD NN_tracks.csv[.gz] (with --frame, --ego)"},
      {.name = "--frame", .value_name = "N", .help = "the recording's Frame_ID to plan at"},
      {.name = "--ego", .value_name = "ID", .help = "the recorded vehicle that plays the ego"},
      {.name = "--desired-speed",
       .value_name = "M/S",
       .help = "the ego's cruise speed (default: the scene's, else 29)"},
      {.name = "--deadline-ms", .value_name = "MS", .help = "planning deadline (default: none)"},
      {.name = "--print-config", .help = "print the planner configuration as JSON and exit"},
      {.name = "--json", .help = "machine-readable output"}};
  AddPlannerOptions(options);
  registry.Add({.path = {"plan"},
                .summary = "plan once for a scene and explain the decision per policy",
                .description =
                    "Runs one MPDM cycle: the predictor's behaviour likelihoods seed the sampling\n"
                    "of neighbour scenarios, every ego policy (lane keep / change left / change\n"
                    "right x keep / accelerate / decelerate) is simulated closed loop with each\n"
                    "for the horizon, and the best risk-adjusted reward wins. The table shows\n"
                    "every policy's score, expected reward, worst case, CVaR and reward terms.",
                .options = options,
                .run = RunPlan});
}

}  // namespace mpdm::cli
