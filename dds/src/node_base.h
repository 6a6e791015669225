#pragma once
// What every node has: a participant, a stop guard condition and a clock (private to dds/).

#include <atomic>
#include <chrono>
#include <functional>
#include <string>

#include "mpdm/common/road.h"
#include "mpdm/dds/entities.h"
#include "mpdm/dds/node_options.h"
#include "mpdm/dds/topics.h"

namespace mpdm::dds::internal {

// Wait-set tokens.
inline constexpr dds_attach_t kStopToken = 1;

// Seconds on the steady clock (receive times, cycle timing).
double Now();

// A source's road on mpdm/road, written once (RoadQos: transient-local, so a planner that
// starts later still gets it).
class RoadPublisher {
 public:
  RoadPublisher(const Participant& participant, const Road& road, std::uint32_t version = 1);
  int readers() const { return writer_.MatchedReaders(); }

 private:
  Topic<mpdm_msgs_RoadDescription> topic_;
  Writer<mpdm_msgs_RoadDescription> writer_;
};

class NodeBase {
 public:
  explicit NodeBase(const NodeOptions& options);

  // Thread-safe.
  void Stop();
  bool stopped() const { return stop_.load(std::memory_order_acquire); }

  // Sleeps until Now() >= until or Stop(); false when stopped. `on_wake` runs after every wake-up
  // of the wait set (it must consume what woke it, e.g. take a reader's samples).
  bool SleepUntil(double until, const std::function<void()>& on_wake = {}) const;

  // Calls options.log with the line at most once per log_interval_s; `make` builds the line only
  // then.
  template <class F>
  void MaybeLog(double now, F&& make) {
    if (!options_.log || options_.log_interval_s <= 0 || now < next_log_) return;
    next_log_ = now + options_.log_interval_s;
    options_.log(make());
  }
  void Log(const std::string& line) const {
    if (options_.log) options_.log(line);
  }

  // Logs a line for each endpoint (a Reader or Writer) that DDS refused to match with a remote
  // one since the last call: a deadline or reliability mismatch is otherwise silent (nothing
  // arrives). Returns the refusals counted.
  template <class... Endpoints>
  long ReportIncompatibleQos(const char* node, const Endpoints&... endpoints) const {
    long refused = 0;
    (Report(node, endpoints.topic(), endpoints.TakeIncompatibleQos(), refused), ...);
    return refused;
  }

  const NodeOptions& options() const { return options_; }
  const Participant& participant() const { return participant_; }
  const WaitSet& waitset() const { return waitset_; }

 private:
  void Report(const char* node, const std::string& topic, const IncompatibleQos& s,
              long& refused) const;

  NodeOptions options_;
  Participant participant_;
  GuardCondition stop_condition_;
  WaitSet waitset_;
  std::atomic<bool> stop_{false};
  double next_log_ = 0;
};

}  // namespace mpdm::dds::internal
