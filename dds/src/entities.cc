#include "mpdm/dds/entities.h"

#include <cmath>

#include "mpdm/common/error.h"

namespace mpdm::dds {

DdsError::DdsError(std::string call, dds_return_t code)
    : std::runtime_error(call + ": " + dds_strretcode(code)), call_(std::move(call)), code_(code) {}

dds_return_t Check(dds_return_t rc, std::string_view call) {
  if (rc < 0) throw DdsError(std::string(call), rc);
  return rc;
}

dds_duration_t ToDuration(double seconds) {
  CheckArgument(seconds >= 0, "duration", "must be non-negative, got " + FormatNumber(seconds));
  // int64 nanoseconds overflow after ~292 years; anything that long is "never".
  if (seconds > 9.0e9) return DDS_INFINITY;
  return static_cast<dds_duration_t>(std::llround(seconds * 1e9));
}

std::string QosPolicyName(std::uint32_t policy_id) {
  switch (policy_id) {
    case DDS_DURABILITY_QOS_POLICY_ID:
      return "DURABILITY";
    case DDS_DEADLINE_QOS_POLICY_ID:
      return "DEADLINE";
    case DDS_LIVELINESS_QOS_POLICY_ID:
      return "LIVELINESS";
    case DDS_RELIABILITY_QOS_POLICY_ID:
      return "RELIABILITY";
    case DDS_OWNERSHIP_QOS_POLICY_ID:
      return "OWNERSHIP";
    case DDS_DESTINATIONORDER_QOS_POLICY_ID:
      return "DESTINATION_ORDER";
    case DDS_PRESENTATION_QOS_POLICY_ID:
      return "PRESENTATION";
    case DDS_LATENCYBUDGET_QOS_POLICY_ID:
      return "LATENCY_BUDGET";
    case DDS_PARTITION_QOS_POLICY_ID:
      return "PARTITION";
    case DDS_DATA_REPRESENTATION_QOS_POLICY_ID:
      return "DATA_REPRESENTATION";
    default:
      return "policy " + std::to_string(policy_id);
  }
}

Entity::~Entity() {
  // Deleting an entity that its parent already deleted returns ALREADY_DELETED: harmless.
  if (handle_ > 0) dds_delete(handle_);
}

Entity& Entity::operator=(Entity&& other) noexcept {
  if (this != &other) {
    if (handle_ > 0) dds_delete(handle_);
    handle_ = std::exchange(other.handle_, 0);
  }
  return *this;
}

Qos::Qos() : qos_(dds_create_qos()) {}
Qos::~Qos() { dds_delete_qos(qos_); }
Qos::Qos(const Qos& other) : qos_(dds_create_qos()) { dds_copy_qos(qos_, other.qos_); }
Qos& Qos::operator=(const Qos& other) {
  if (this != &other) dds_copy_qos(qos_, other.qos_);
  return *this;
}

Qos& Qos::Reliable(double max_blocking_s) {
  dds_qset_reliability(qos_, DDS_RELIABILITY_RELIABLE, ToDuration(max_blocking_s));
  return *this;
}

Qos& Qos::BestEffort() {
  dds_qset_reliability(qos_, DDS_RELIABILITY_BEST_EFFORT, 0);
  return *this;
}

Qos& Qos::KeepLast(int depth) {
  CheckArgument(depth >= 1, "history depth", "must be >= 1, got " + std::to_string(depth));
  dds_qset_history(qos_, DDS_HISTORY_KEEP_LAST, depth);
  return *this;
}

Qos& Qos::Volatile() {
  dds_qset_durability(qos_, DDS_DURABILITY_VOLATILE);
  return *this;
}

Qos& Qos::TransientLocal() {
  dds_qset_durability(qos_, DDS_DURABILITY_TRANSIENT_LOCAL);
  return *this;
}

Qos& Qos::Deadline(double period_s) {
  CheckPositive(period_s, "deadline period (s)");
  dds_qset_deadline(qos_, ToDuration(period_s));
  return *this;
}

Qos& Qos::Property(const std::string& name, const std::string& value) {
  CheckArgument(!name.empty(), "QoS property", "name must not be empty");
  dds_qset_prop(qos_, name.c_str(), value.c_str());
  return *this;
}

Participant::Participant(dds_domainid_t domain, const std::string& config_xml)
    : Participant(domain, Qos(), config_xml) {}

Participant::Participant(dds_domainid_t domain, const Qos& qos, const std::string& config_xml)
    : domain_id_(domain) {
  const std::string id = std::to_string(domain);
  if (!config_xml.empty()) {
    domain_ = Entity(
        Check(dds_create_domain(domain, config_xml.c_str()), "dds_create_domain(" + id + ")"));
  }
  participant_ = Entity(Check(dds_create_participant(domain, qos.get(), nullptr),
                              "dds_create_participant(domain " + id + ")"));
}

GuardCondition::GuardCondition(const Participant& participant)
    : entity_(Check(dds_create_guardcondition(participant.handle()), "dds_create_guardcondition")) {
}

void GuardCondition::Trigger() const {
  Check(dds_set_guardcondition(entity_.handle(), true), "dds_set_guardcondition");
}

void GuardCondition::Reset() const {
  Check(dds_set_guardcondition(entity_.handle(), false), "dds_set_guardcondition");
}

bool GuardCondition::triggered() const {
  bool t = false;
  Check(dds_read_guardcondition(entity_.handle(), &t), "dds_read_guardcondition");
  return t;
}

WaitSet::WaitSet(const Participant& participant)
    : entity_(Check(dds_create_waitset(participant.handle()), "dds_create_waitset")) {}

void WaitSet::Attach(dds_entity_t entity, dds_attach_t token) const {
  Check(dds_waitset_attach(entity_.handle(), entity, token), "dds_waitset_attach");
}

std::vector<dds_attach_t> WaitSet::Wait(double timeout_s) const {
  std::vector<dds_attach_t> triggered(16);
  const dds_return_t n = Check(
      dds_waitset_wait(entity_.handle(), triggered.data(), triggered.size(), ToDuration(timeout_s)),
      "dds_waitset_wait");
  triggered.resize(std::min<std::size_t>(static_cast<std::size_t>(n), triggered.size()));
  return triggered;
}

}  // namespace mpdm::dds
