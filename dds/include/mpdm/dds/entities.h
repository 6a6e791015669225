#pragma once
// A typed RAII layer over Cyclone DDS's C API: every entity is owned by one C++ object that
// deletes it (and, as Cyclone does, its children) on destruction; every failing call (return code
// < 0) becomes a DdsError naming the call and carrying dds_strretcode's text.
//
// Message types are the C structs idlc generates (msgs/); MessageTraits<T> (topics.h) names each
// type's topic descriptor. Samples read from a reader are loans of Cyclone's memory, returned when
// the LoanedSamples holding them is destroyed, so strings and sequences in them stay valid exactly
// as long as that object.
//
// Thread safety: as Cyclone's C API (entities may be used from several threads); one
// LoanedSamples must not be shared between threads.

#include <dds/dds.h>

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace mpdm::dds {

// A failed DDS call: what() reads "CALL: TEXT" (e.g. "dds_create_writer(mpdm/ego_state): Bad
// parameter").
class DdsError : public std::runtime_error {
 public:
  DdsError(std::string call, dds_return_t code);
  dds_return_t code() const { return code_; }
  const std::string& call() const { return call_; }

 private:
  std::string call_;
  dds_return_t code_;
};

// Returns rc when >= 0; throws DdsError(call, rc) otherwise.
dds_return_t Check(dds_return_t rc, std::string_view call);

// Seconds as a DDS duration; +infinity (or any value beyond ~292 years) is DDS_INFINITY.
// Precondition: seconds >= 0 and not NaN (std::invalid_argument otherwise).
dds_duration_t ToDuration(double seconds);

// Owns one entity handle (0: none). Move-only.
class Entity {
 public:
  Entity() = default;
  // Takes ownership of `handle`, which must be the result of a successful create call.
  explicit Entity(dds_entity_t handle) : handle_(handle) {}
  ~Entity();
  Entity(Entity&& other) noexcept : handle_(std::exchange(other.handle_, 0)) {}
  Entity& operator=(Entity&& other) noexcept;
  Entity(const Entity&) = delete;
  Entity& operator=(const Entity&) = delete;

  dds_entity_t handle() const { return handle_; }

 private:
  dds_entity_t handle_ = 0;
};

// A QoS policy set, built fluently: Qos().Reliable().KeepLast(1).Deadline(0.3).
class Qos {
 public:
  Qos();
  ~Qos();
  Qos(const Qos& other);
  Qos& operator=(const Qos& other);

  // Reliable delivery; a write blocks at most max_blocking_s when the reader's history is full.
  Qos& Reliable(double max_blocking_s = 0.1);
  Qos& BestEffort();
  // Keep the last `depth` (>= 1) samples per instance (key).
  Qos& KeepLast(int depth);
  // Samples are not kept for late joiners: a restarted node starts from live data.
  Qos& Volatile();
  // The writer keeps its last samples for readers that join later (which must ask for it too).
  Qos& TransientLocal();
  // A writer offers (a reader requests) a new sample per instance at least every period_s;
  // otherwise the offered (requested) deadline-missed status fires. Precondition: period_s > 0.
  Qos& Deadline(double period_s);
  // A name-value property (participant QoS; the dds.sec.* names configure DDS Security,
  // security.h). Precondition: name not empty.
  Qos& Property(const std::string& name, const std::string& value);

  const dds_qos_t* get() const { return qos_; }

 private:
  dds_qos_t* qos_;
};

// A domain participant. With a non-empty `config_xml` the domain is created from that Cyclone
// configuration (XML text or a file:// URI list, as CYCLONEDDS_URI takes), else from the
// environment (CYCLONEDDS_URI) or Cyclone's defaults. Throws DdsError when the domain cannot be
// created (e.g. a bad configuration or a domain of this id created with another configuration in
// this process) or the participant refused (with `qos`: e.g. security files Cyclone rejects).
class Participant {
 public:
  explicit Participant(dds_domainid_t domain, const std::string& config_xml = "");
  Participant(dds_domainid_t domain, const Qos& qos, const std::string& config_xml = "");
  dds_entity_t handle() const { return participant_.handle(); }
  dds_domainid_t domain() const { return domain_id_; }

 private:
  dds_domainid_t domain_id_;
  Entity domain_;  // declared first: deleted after the participant
  Entity participant_;
};

template <class T>
struct MessageTraits;  // static const dds_topic_descriptor_t& descriptor(); see topics.h

template <class T>
class Topic {
 public:
  // Throws DdsError (e.g. a name used with another type).
  Topic(const Participant& participant, std::string name)
      : name_(std::move(name)),
        entity_(Check(dds_create_topic(participant.handle(), &MessageTraits<T>::descriptor(),
                                       name_.c_str(), nullptr, nullptr),
                      "dds_create_topic(" + name_ + ")")) {}
  const std::string& name() const { return name_; }
  dds_entity_t handle() const { return entity_.handle(); }

 private:
  std::string name_;
  Entity entity_;
};

// A reader's requested- or a writer's offered-incompatible-QoS status: remote endpoints DDS
// refused to match (silently, but for this status), with the policy of the last refusal.
struct IncompatibleQos {
  std::uint32_t total = 0;
  std::int32_t change = 0;  // since the last call
  std::string policy;       // "DEADLINE", "RELIABILITY", ... ("" when none yet)
};
// The name of a QoS policy id ("DEADLINE"), "policy N" for one without a name here.
std::string QosPolicyName(std::uint32_t policy_id);

namespace internal {
// The offered (writer) or requested (reader) status alike: both structs have the same fields.
template <class Status>
IncompatibleQos GetIncompatibleQos(dds_return_t (*get)(dds_entity_t, Status*), dds_entity_t entity,
                                   const std::string& call) {
  Status s;
  Check(get(entity, &s), call);
  return {s.total_count, s.total_count_change,
          s.total_count ? QosPolicyName(s.last_policy_id) : ""};
}
}  // namespace internal

template <class T>
class Writer {
 public:
  Writer(const Participant& participant, const Topic<T>& topic, const Qos& qos)
      : topic_(topic.name()),
        entity_(Check(dds_create_writer(participant.handle(), topic.handle(), qos.get(), nullptr),
                      "dds_create_writer(" + topic_ + ")")) {}

  void Write(const T& sample) const {
    Check(dds_write(entity_.handle(), &sample), "dds_write(" + topic_ + ")");
  }
  // Tells readers the instance of sample's key is gone (only the key fields are read). A
  // disposed instance no longer counts for the offered deadline.
  void Dispose(const T& sample) const {
    Check(dds_dispose(entity_.handle(), &sample), "dds_dispose(" + topic_ + ")");
  }
  // Readers DDS did not match because their QoS requests more than this writer offers.
  IncompatibleQos TakeIncompatibleQos() const {
    return internal::GetIncompatibleQos(&dds_get_offered_incompatible_qos_status, entity_.handle(),
                                        "dds_get_offered_incompatible_qos_status(" + topic_ + ")");
  }
  const std::string& topic() const { return topic_; }
  // Readers currently matched.
  int MatchedReaders() const {
    dds_publication_matched_status_t s;
    Check(dds_get_publication_matched_status(entity_.handle(), &s),
          "dds_get_publication_matched_status(" + topic_ + ")");
    return static_cast<int>(s.current_count);
  }
  dds_entity_t handle() const { return entity_.handle(); }

 private:
  std::string topic_;
  Entity entity_;
};

// Samples taken or read from a reader: Cyclone's loan, returned on destruction. Invalid samples
// (valid(i) false) carry only the key and the instance state (e.g. a disposed instance).
template <class T>
class LoanedSamples {
 public:
  LoanedSamples(dds_entity_t reader, std::vector<void*> buffer, std::vector<dds_sample_info_t> info,
                int count)
      : reader_(reader), buffer_(std::move(buffer)), info_(std::move(info)), count_(count) {}
  ~LoanedSamples() {
    if (count_ > 0) dds_return_loan(reader_, buffer_.data(), count_);
  }
  LoanedSamples(const LoanedSamples&) = delete;
  LoanedSamples& operator=(const LoanedSamples&) = delete;

  std::size_t size() const { return static_cast<std::size_t>(count_); }
  const T& sample(std::size_t i) const { return *static_cast<const T*>(buffer_[i]); }
  const dds_sample_info_t& info(std::size_t i) const { return info_[i]; }
  bool valid(std::size_t i) const { return info_[i].valid_data; }

 private:
  dds_entity_t reader_;
  std::vector<void*> buffer_;
  std::vector<dds_sample_info_t> info_;
  int count_;
};

// Counts of a reader's requested-deadline-missed status (DDS semantics: total since creation and
// the change since the last call).
struct DeadlineMissed {
  std::uint32_t total = 0;
  std::int32_t change = 0;
};

template <class T>
class Reader {
 public:
  // The reader triggers a WaitSet it is attached to on data available and on a missed deadline.
  Reader(const Participant& participant, const Topic<T>& topic, const Qos& qos)
      : topic_(topic.name()),
        entity_(Check(dds_create_reader(participant.handle(), topic.handle(), qos.get(), nullptr),
                      "dds_create_reader(" + topic_ + ")")) {
    Check(dds_set_status_mask(entity_.handle(),
                              DDS_DATA_AVAILABLE_STATUS | DDS_REQUESTED_DEADLINE_MISSED_STATUS),
          "dds_set_status_mask(" + topic_ + ")");
  }

  // Removes up to `max` samples from the reader's cache.
  LoanedSamples<T> Take(int max = 256) const { return Get(max, true); }
  // The same, leaving them in the cache (marked read).
  LoanedSamples<T> Read(int max = 256) const { return Get(max, false); }

  // Resets the change counter (and the status that triggers a WaitSet).
  DeadlineMissed TakeDeadlineMissed() const {
    dds_requested_deadline_missed_status_t s;
    Check(dds_get_requested_deadline_missed_status(entity_.handle(), &s),
          "dds_get_requested_deadline_missed_status(" + topic_ + ")");
    return {s.total_count, s.total_count_change};
  }
  // Writers DDS did not match because they offer less than this reader requests (e.g. a longer
  // deadline period).
  IncompatibleQos TakeIncompatibleQos() const {
    return internal::GetIncompatibleQos(
        &dds_get_requested_incompatible_qos_status, entity_.handle(),
        "dds_get_requested_incompatible_qos_status(" + topic_ + ")");
  }
  const std::string& topic() const { return topic_; }
  int MatchedWriters() const {
    dds_subscription_matched_status_t s;
    Check(dds_get_subscription_matched_status(entity_.handle(), &s),
          "dds_get_subscription_matched_status(" + topic_ + ")");
    return static_cast<int>(s.current_count);
  }
  dds_entity_t handle() const { return entity_.handle(); }

 private:
  LoanedSamples<T> Get(int max, bool take) const {
    std::vector<void*> buffer(static_cast<std::size_t>(max), nullptr);
    std::vector<dds_sample_info_t> info(static_cast<std::size_t>(max));
    const std::size_t n = static_cast<std::size_t>(max);
    const dds_return_t count =
        take ? dds_take(entity_.handle(), buffer.data(), info.data(), n, static_cast<uint32_t>(n))
             : dds_read(entity_.handle(), buffer.data(), info.data(), n, static_cast<uint32_t>(n));
    Check(count, (take ? "dds_take(" : "dds_read(") + topic_ + ")");
    return LoanedSamples<T>(entity_.handle(), std::move(buffer), std::move(info), count);
  }

  std::string topic_;
  Entity entity_;
};

// A condition the application sets, e.g. to wake a waiting node for a clean shutdown.
class GuardCondition {
 public:
  explicit GuardCondition(const Participant& participant);
  void Trigger() const;
  void Reset() const;
  bool triggered() const;
  dds_entity_t handle() const { return entity_.handle(); }

 private:
  Entity entity_;
};

class WaitSet {
 public:
  explicit WaitSet(const Participant& participant);
  // `entity` (a reader, writer or condition handle) wakes Wait, which then reports `token`.
  // The entity must stay alive while attached (deleting it detaches it).
  void Attach(dds_entity_t entity, dds_attach_t token) const;
  // Blocks until an attached entity triggers or timeout_s (>= 0) passes; the tokens of the
  // triggered entities (empty on timeout).
  std::vector<dds_attach_t> Wait(double timeout_s) const;

 private:
  Entity entity_;
};

}  // namespace mpdm::dds
