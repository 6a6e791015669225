// dds_soak: the planner node under load and faults for a long time (docs/dds.md, "Soak"). Not a
// unit test: scripts/dds_soak.sh runs it for 30 minutes. A `mpdm node planner` child on its own
// domain; this process is its sources:
//   - the main source: N vehicles around the ego on sim:us101-free at 10 Hz, restarted (its
//     participant deleted and created again) every --restart-s, as a replay that restarts;
//   - a fast source: 5 more vehicles written at 100 Hz;
//   - a vehicle that appears and disappears (written, then disposed) every other frame;
//   - every --burst-s, 1,000 malformed samples (NaN positions, each its own vehicle, disposed
//     after): the planner must count every one (non_finite).
// It reads the decisions and checks that the stream never falls silent for longer than the
// output deadline (0.5 s), and samples the planner's resident memory every minute.
// Prints one line per minute and a JSON summary at the end (also to --out); exit 1 when a
// check fails.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <memory>
#include <regex>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

#include "mpdm/dds/convert.h"
#include "mpdm/dds/sources.h"
#include "mpdm/dds/topics.h"
#include "test_support.h"

namespace mpdm::dds {
namespace {

double NowS() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// kB, from /proc/PID/status ("VmRSS" now, "VmHWM" the peak); -1 when unreadable.
long ProcKb(pid_t pid, const std::string& field) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.starts_with(field + ":")) return std::stol(line.substr(field.size() + 1));
  }
  return -1;
}

struct Options {
  double minutes = 30, restart_s = 60, burst_s = 30;
  int vehicles = 100;
  std::string model = "vbin", out;
};

Options Parse(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "-h" || a == "--help") {
      std::printf(
          "usage: dds_soak [--minutes M (30)] [--vehicles N (100)] [--restart-s S (60)]\n"
          "                [--burst-s S (30)] [--model NAME (vbin)] [--out FILE.json]\n");
      std::exit(0);
    }
    if (i + 1 >= argc) throw std::invalid_argument(a + ": needs a value (see --help)");
    const std::string v = argv[++i];
    if (a == "--minutes") {
      o.minutes = std::stod(v);
    } else if (a == "--vehicles") {
      o.vehicles = std::stoi(v);
    } else if (a == "--restart-s") {
      o.restart_s = std::stod(v);
    } else if (a == "--burst-s") {
      o.burst_s = std::stod(v);
    } else if (a == "--model") {
      o.model = v;
    } else if (a == "--out") {
      o.out = v;
    } else {
      throw std::invalid_argument("unknown option " + a + " (see --help)");
    }
  }
  if (!(o.minutes > 0) || o.vehicles < 1 || !(o.restart_s > 0) || !(o.burst_s > 0)) {
    throw std::invalid_argument("--minutes, --vehicles, --restart-s, --burst-s must be positive");
  }
  return o;
}

long CountOf(const std::string& summary, const std::string& reason) {
  std::smatch m;
  if (std::regex_search(summary, m, std::regex(reason + "=([0-9]+)"))) return std::stol(m[1]);
  return 0;
}

int Run(const Options& o) {
  UseLoopbackConfigUnlessSet();
  const int domain = testing::TestDomain(0);
  const std::string log = (std::filesystem::temp_directory_path() /
                           ("mpdm_dds_soak_" + std::to_string(getpid()) + ".log"))
                              .string();
  testing::Child planner(MPDM_BINARY,
                         {"node", "planner", "--model", o.model, "--road", "sim:us101-free",
                          "--domain", std::to_string(domain), "--log-interval", "60", "--json"},
                         log);
  const Road road = SimRoad("us101-free");
  const Participant fast_participant(domain);
  const testing::SourceEndpoints fast(fast_participant);
  auto main_participant = std::make_unique<Participant>(domain);
  auto main = std::make_unique<testing::SourceEndpoints>(*main_participant);

  const int per_lane = std::max(1, o.vehicles / 5);
  const double spacing = std::min(40.0, 300.0 / per_lane);
  const double start = NowS();
  const double end = start + 60.0 * o.minutes;
  double next_frame = start, next_restart = start + o.restart_s, next_burst = start + o.burst_s;
  double next_minute = start + 60.0, last_decision = std::numeric_limits<double>::quiet_NaN();
  double max_gap = 0;
  long decisions = 0, fallbacks = 0, late = 0, restarts = 0, malformed = 0, frames = 0;
  long rss_after_first_minute = -1;
  nlohmann::json minutes = nlohmann::json::array();
  // Stamps increase throughout; positions start over with every restart (a replay played from
  // its start again), at most 60 s in, so that the scene stays on the road.
  double scene_start = 0;
  const auto at = [&](std::int64_t id, int lane, double s0, double t) {
    StateSample sample =
        testing::OnLane(road, id, lane, s0, 25.0, std::fmod(t - scene_start, 60.0));
    sample.stamp = t;
    return sample;
  };
  for (int k = 0; NowS() < end && planner.Running(); ++k) {
    const double t = 0.1 * k;
    const double now = NowS();
    if (now >= next_restart) {  // the replay restarts: new participant, new writers
      main.reset();
      main_participant = std::make_unique<Participant>(domain);
      main = std::make_unique<testing::SourceEndpoints>(*main_participant);
      next_restart += o.restart_s;
      scene_start = t;
      ++restarts;
    }
    for (int i = 0; i < o.vehicles; ++i) {
      const int lane = 1 + i % 5;
      double s = 400.0 + spacing * (i / 5 - per_lane / 2) + (lane % 2) * 0.5 * spacing;
      if (lane == 3 && std::abs(s - 400.0) < 12.0) s += 15.0;
      main->vehicle_writer.Write(ToTrackedMsg(at(10 + i, lane, s, t)));
    }
    const auto blink = ToTrackedMsg(at(3000, 4, 380.0, t));
    if (k % 2 == 0) {
      main->vehicle_writer.Write(blink);
    } else {
      main->vehicle_writer.Dispose(blink);
    }
    main->ego_writer.Write(ToEgoMsg(at(1, 3, 400.0, t)));
    if (now >= next_burst) {  // 1,000 malformed samples, each its own vehicle
      for (int i = 0; i < 1000; ++i) {
        StateSample bad = at(500000 + i, 2, 300.0, t);
        bad.state.x = std::numeric_limits<double>::quiet_NaN();
        fast.vehicle_writer.Write(ToTrackedMsg(bad));
        fast.vehicle_writer.Dispose(ToTrackedMsg(bad));
      }
      malformed += 1000;
      next_burst += o.burst_s;
    }
    ++frames;
    next_frame += 0.1;
    // The fast source: 10 writes of its 5 vehicles within the frame, reading decisions between.
    for (int j = 0; j < 10; ++j) {
      for (int i = 0; i < 5; ++i) {
        fast.vehicle_writer.Write(ToTrackedMsg(at(2000 + i, 1 + i, 520.0, t + 0.01 * j)));
      }
      const double until = std::min(next_frame, NowS() + 0.01);
      fast.waitset.Wait(std::max(0.0, until - NowS()));
      const auto samples = fast.decisions.Take();
      const double received = NowS();
      for (std::size_t i = 0; i < samples.size(); ++i) {
        if (!samples.valid(i)) continue;
        if (!std::isnan(last_decision)) {
          max_gap = std::max(max_gap, received - last_decision);
          late += received - last_decision > kOutputDeadlineS ? 1 : 0;
        }
        last_decision = received;
        ++decisions;
        fallbacks += samples.sample(i).fallback ? 1 : 0;
      }
    }
    if (NowS() >= next_minute) {
      const long rss = ProcKb(planner.pid(), "VmRSS");
      if (rss_after_first_minute < 0) rss_after_first_minute = rss;
      minutes.push_back({{"minute", minutes.size() + 1},
                         {"rss_kb", rss},
                         {"decisions", decisions},
                         {"fallbacks", fallbacks},
                         {"late", late}});
      std::fprintf(stderr,
                   "soak: minute %zu | planner RSS %.1f MB | decisions %ld (fallback %ld) | "
                   "longest silence %.2f s (%ld over %.1f s) | restarts %ld | malformed %ld\n",
                   minutes.size(), rss / 1024.0, decisions, fallbacks, max_gap, late,
                   kOutputDeadlineS, restarts, malformed);
      next_minute += 60.0;
    }
    const double slack = next_frame - NowS();
    if (slack > 0) std::this_thread::sleep_for(std::chrono::duration<double>(slack));
  }
  const bool alive = planner.Running();
  const long rss_end = ProcKb(planner.pid(), "VmRSS");
  const long hwm = ProcKb(planner.pid(), "VmHWM");
  const int rc = planner.Terminate(10.0);
  const nlohmann::json counters = testing::LastJson(planner.Log());
  const std::string dropped = counters.value("dropped_by_reason", std::string());
  const long non_finite = CountOf(dropped, "non_finite");
  const double growth = rss_after_first_minute > 0
                            ? static_cast<double>(rss_end) / rss_after_first_minute - 1.0
                            : std::numeric_limits<double>::quiet_NaN();
  nlohmann::json summary = {{"minutes", o.minutes},
                            {"vehicles", o.vehicles},
                            {"model", o.model},
                            {"frames", frames},
                            {"restarts", restarts},
                            {"malformed_written", malformed},
                            {"planner_alive_at_end", alive},
                            {"planner_exit_code", rc},
                            {"planner_counters", counters},
                            {"non_finite_counted", non_finite},
                            {"decisions", decisions},
                            {"fallbacks", fallbacks},
                            {"longest_silence_s", max_gap},
                            {"silences_over_deadline", late},
                            {"rss_after_first_minute_kb", rss_after_first_minute},
                            {"rss_end_kb", rss_end},
                            {"peak_rss_kb", hwm},
                            {"rss_growth", growth},
                            {"per_minute", minutes},
                            {"planner_log", log}};
  const bool ok = alive && rc == 0 && non_finite == malformed && late == 0 &&
                  std::isfinite(growth) && growth <= 0.05;
  summary["ok"] = ok;
  std::printf("%s\n", summary.dump(2).c_str());
  if (!o.out.empty()) std::ofstream(o.out) << summary.dump(2) << "\n";
  return ok ? 0 : 1;
}

}  // namespace
}  // namespace mpdm::dds

int main(int argc, char** argv) {
  try {
    return mpdm::dds::Run(mpdm::dds::Parse(argc, argv));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "dds_soak: %s\n", e.what());
    return 2;
  }
}
