// End-to-end latency of the planner service: from a frame's first vehicle state written to the
// decision planned on that frame received, across processes on the loopback configuration.
//
//   BM_EndToEnd/<model>/<vehicles>  a `mpdm node planner --model MODEL` child on its own domain;
//       this process writes 10 Hz frames (vehicles, then the ego) of a 5-lane straight road
//       (sim:us101-free) for 3 s of warm-up and 15 s measured, and reads the decisions.
//   Counters: p50_ms, p99_ms, max_ms of the end-to-end latency; plan_p50_ms, plan_p99_ms of the
//   planner's own cycle time (PlannerDecision.planning_time); frames and decisions (a frame
//   without a decision: the planner was still busy with the previous one).
// The transport floor beside it: ddsperf ping / pong (docs/dds.md).
//
// MPDM_DDS_SECURITY=DIR (a directory of scripts/dds_security.sh) runs both sides with DDS
// Security: the planner with DIR/planner, this process with DIR/sim.

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <vector>

#include <benchmark/benchmark.h>

#include "mpdm/common/statistics.h"
#include "mpdm/dds/entities.h"
#include "mpdm/dds/security.h"
#include "mpdm/dds/sources.h"
#include "mpdm/dds/topics.h"
#include "test_support.h"

namespace mpdm::dds {
namespace {

double NowS() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

void BM_EndToEnd(benchmark::State& state, const char* model) {
  const int n = static_cast<int>(state.range(0));
  UseLoopbackConfigUnlessSet();
  const int domain = testing::TestDomain(static_cast<int>(state.range(0) % 7) + (model[0] == 'c'));
  const std::string log = (std::filesystem::temp_directory_path() /
                           ("mpdm_dds_latency_" + std::to_string(n) + "_" + model + ".log"))
                              .string();
  std::filesystem::remove(log);
  const char* security = std::getenv("MPDM_DDS_SECURITY");
  const std::string secure_dir = security != nullptr ? security : "";
  std::vector<std::string> args = {"node",           "planner",
                                   "--model",        model,
                                   "--road",         "sim:us101-free",
                                   "--domain",       std::to_string(domain),
                                   "--log-interval", "0"};
  if (!secure_dir.empty()) args.insert(args.end(), {"--security", secure_dir + "/planner"});
  testing::Child planner(MPDM_BINARY, args, log);
  const Road road = SimRoad("us101-free");
  const Participant p = MakeParticipant(domain, secure_dir.empty() ? "" : secure_dir + "/sim");
  const testing::SourceEndpoints source(p);

  // Vehicles around the ego (lane 3 of 5, s = 400 m), n / 5 per lane about 300 m / (n / 5) apart.
  const int per_lane = std::max(1, n / 5);
  const double spacing = std::min(40.0, 300.0 / per_lane);
  constexpr int kWarmupFrames = 30, kFrames = 180;
  std::map<double, double> sent;  // stamp -> wall time of the frame's first write
  std::vector<double> latency, planning;
  long decisions = 0;
  for (auto _ : state) {
    double next = NowS();
    for (int k = 0; k < kWarmupFrames + kFrames; ++k) {
      const double t = 0.1 * k;
      const double t0 = NowS();
      for (int i = 0; i < n; ++i) {
        const int lane = 1 + i % 5;
        double s = 400.0 + spacing * (i / 5 - per_lane / 2) + (lane % 2) * 0.5 * spacing;
        if (lane == 3 && std::abs(s - 400.0) < 12.0) s += 15.0;
        source.vehicle_writer.Write(ToTrackedMsg(testing::OnLane(road, 10 + i, lane, s, 25.0, t)));
      }
      source.ego_writer.Write(ToEgoMsg(testing::OnLane(road, 1, 3, 400.0, 25.0, t)));
      if (k >= kWarmupFrames) sent[t] = t0;
      next += 0.1;
      while (NowS() < next) {
        source.waitset.Wait(std::max(0.0, next - NowS()));
        const auto samples = source.decisions.Take();
        const double now = NowS();
        for (std::size_t i = 0; i < samples.size(); ++i) {
          if (!samples.valid(i)) continue;
          const auto it = sent.find(samples.sample(i).stamp);
          if (it == sent.end() || samples.sample(i).fallback) continue;
          latency.push_back(now - it->second);
          planning.push_back(samples.sample(i).planning_time);
          ++decisions;
        }
      }
    }
  }
  planner.Terminate();
  if (latency.empty()) {
    state.SkipWithError(("no decisions received; planner log " + log).c_str());
    return;
  }
  state.counters["p50_ms"] = 1e3 * Percentile(latency, 0.5);
  state.counters["p99_ms"] = 1e3 * Percentile(latency, 0.99);
  state.counters["max_ms"] = 1e3 * Percentile(latency, 1.0);
  state.counters["plan_p50_ms"] = 1e3 * Percentile(planning, 0.5);
  state.counters["plan_p99_ms"] = 1e3 * Percentile(planning, 0.99);
  state.counters["frames"] = kFrames;
  state.counters["decisions"] = static_cast<double>(decisions);
}

BENCHMARK_CAPTURE(BM_EndToEnd, vbin, "vbin")
    ->Arg(30)
    ->Arg(100)
    ->Iterations(1)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_EndToEnd, cv, "cv")
    ->Arg(30)
    ->Arg(100)
    ->Iterations(1)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace mpdm::dds

BENCHMARK_MAIN();
