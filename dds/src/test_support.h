#pragma once
// Support for the DDS tests and the latency benchmark (not part of the library): per-process
// domain ids, child processes of the `mpdm` binary, states on a lane.

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "mpdm/common/road.h"
#include "mpdm/dds/convert.h"
#include "mpdm/dds/entities.h"
#include "mpdm/dds/topics.h"

extern char** environ;

namespace mpdm::dds::testing {

// A DDS domain id for a test process: distinct between the processes ctest runs in parallel
// (derived from the pid) and between the uses within one process (`slot` < 8), within the
// loopback configuration's port range (domain ids up to 230).
inline int TestDomain(int slot) {
  constexpr unsigned kSlots = 8;
  return 1 + static_cast<int>(
                 (static_cast<unsigned>(getpid()) * kSlots + static_cast<unsigned>(slot) % kSlots) %
                 224u);
}

// A child process of `binary` whose stdout and stderr go to `log`; killed (SIGKILL) and reaped
// on destruction, so that a failing test leaks nothing. Throws std::runtime_error when it cannot
// be started.
class Child {
 public:
  Child(const std::string& binary, const std::vector<std::string>& args, std::string log)
      : log_(std::move(log)) {
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 1, log_.c_str(), O_WRONLY | O_CREAT | O_APPEND,
                                     0644);
    posix_spawn_file_actions_adddup2(&actions, 1, 2);
    std::vector<std::string> all = {binary};
    all.insert(all.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (std::string& a : all) argv.push_back(a.data());
    argv.push_back(nullptr);
    const int rc = posix_spawn(&pid_, binary.c_str(), &actions, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    if (rc != 0) throw std::runtime_error("cannot start " + binary);
  }
  ~Child() { Kill(); }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;

  void Kill() {
    if (pid_ <= 0) return;
    kill(pid_, SIGKILL);
    waitpid(pid_, nullptr, 0);
    pid_ = -1;
    exit_code_ = -1;
  }
  // SIGTERM, then the exit code within timeout_s (SIGKILL and -1 when it does not exit); the
  // exit code it already had when it exited before.
  int Terminate(double timeout_s = 5.0) {
    if (pid_ > 0) kill(pid_, SIGTERM);
    return Wait(timeout_s);
  }
  // The exit code once it exits, at most timeout_s from now (then SIGKILL and -1); -1 for a
  // process killed by a signal.
  int Wait(double timeout_s) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (Running()) {
      if (std::chrono::steady_clock::now() >= end) {
        Kill();
        return -1;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return exit_code_;
  }
  // Whether it has not exited yet; reaps it (keeping its exit code for Wait) once it has.
  bool Running() {
    if (pid_ <= 0) return false;
    int status = 0;
    if (waitpid(pid_, &status, WNOHANG) != pid_) return true;
    pid_ = -1;
    exit_code_ = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    return false;
  }
  pid_t pid() const { return pid_; }  // -1 once reaped
  std::string Log() const {
    std::ifstream in(log_);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  }

 private:
  std::string log_;
  pid_t pid_ = -1;
  int exit_code_ = -1;  // once reaped
};

// What a source needs on its participant: writers of the state topics and a reader of the
// decisions, attached to a wait set (token 1).
struct SourceEndpoints {
  explicit SourceEndpoints(const Participant& p)
      : ego_topic(p, kEgoStateTopic),
        vehicle_topic(p, kTrackedVehiclesTopic),
        decision_topic(p, kPlannerDecisionTopic),
        ego_writer(p, ego_topic, StateQos()),
        vehicle_writer(p, vehicle_topic, StateQos()),
        decisions(p, decision_topic, OutputQos(kNoDeadline)),
        waitset(p) {
    waitset.Attach(decisions.handle(), 1);
  }
  Topic<mpdm_msgs_EgoState> ego_topic;
  Topic<mpdm_msgs_TrackedVehicleState> vehicle_topic;
  Topic<mpdm_msgs_PlannerDecision> decision_topic;
  Writer<mpdm_msgs_EgoState> ego_writer;
  Writer<mpdm_msgs_TrackedVehicleState> vehicle_writer;
  Reader<mpdm_msgs_PlannerDecision> decisions;
  WaitSet waitset;
};

// The last JSON object in `log`, an empty object when there is none: the children print one at
// the end, on one line or (the planner's --json) indented from a line "{" to a line "}".
inline nlohmann::json LastJson(const std::string& log) {
  nlohmann::json found = nlohmann::json::object();
  std::size_t pos = 0;
  while ((pos = log.find('{', pos)) != std::string::npos) {
    const std::size_t end = log.find("\n}", pos);
    const std::size_t line_end = log.find('\n', pos);
    std::size_t next = pos + 1;
    for (const std::size_t stop : {line_end, end == std::string::npos ? end : end + 2}) {
      if (stop == std::string::npos) continue;
      const auto j = nlohmann::json::parse(log.substr(pos, stop - pos), nullptr, false);
      if (!j.is_discarded() && j.is_object()) {
        found = j;
        next = stop;  // its inner objects are not candidates
      }
    }
    pos = next;
  }
  return found;
}

// A vehicle on a lane centre at road position s0 + speed * t, heading along the road.
inline StateSample OnLane(const Road& road, std::int64_t id, int lane, double s0, double speed,
                          double t) {
  const double s = s0 + speed * t;
  const Eigen::Vector2d p = road.reference().ToCartesian({s, road.lane(lane).centre_offset(s)});
  return {
      .id = id,
      .stamp = t,
      .state = {.x = p.x(), .y = p.y(), .heading = road.reference().HeadingAt(s), .speed = speed},
      .shape = {},
      .lane_id = lane};
}

}  // namespace mpdm::dds::testing
