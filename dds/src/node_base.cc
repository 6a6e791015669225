#include "node_base.h"

#include "mpdm/common/error.h"
#include "mpdm/dds/convert.h"
#include "mpdm/dds/security.h"

namespace mpdm::dds::internal {

double Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

NodeBase::NodeBase(const NodeOptions& options)
    : options_(options),
      participant_(MakeParticipant(options.domain, options.security_dir)),
      stop_condition_(participant_),
      waitset_(participant_) {
  CheckPositive(options.state_deadline_s, "state_deadline_s");
  waitset_.Attach(stop_condition_.handle(), kStopToken);
  next_log_ = Now() + options.log_interval_s;
}

void NodeBase::Report(const char* node, const std::string& topic, const IncompatibleQos& s,
                      long& refused) const {
  if (s.change <= 0) return;
  refused += s.change;
  const std::string hint =
      s.policy == "DEADLINE"
          ? " (a writer must offer a deadline no longer than its readers request; "
            "--state-deadline is " +
                FormatNumber(options_.state_deadline_s) + " s here)"
          : "";
  Log(std::string(node) + ": QoS mismatch on " + topic + ": " + std::to_string(s.change) +
      " remote endpoint(s) not matched, policy " + s.policy + hint +
      "; nothing flows between them (docs/dds.md)");
}

RoadPublisher::RoadPublisher(const Participant& participant, const Road& road,
                             std::uint32_t version)
    : topic_(participant, kRoadTopic), writer_(participant, topic_, RoadQos()) {
  const RoadMessage message(road, version);
  writer_.Write(message.msg());
}

void NodeBase::Stop() {
  stop_.store(true, std::memory_order_release);
  stop_condition_.Trigger();
}

bool NodeBase::SleepUntil(double until, const std::function<void()>& on_wake) const {
  for (double now = Now(); !stopped() && now < until; now = Now()) {
    // Attached readers wake the wait early: loop until the time.
    if (!waitset_.Wait(until - now).empty() && on_wake) on_wake();
  }
  return !stopped();
}

}  // namespace mpdm::dds::internal
