#include "mpdm/dds/road_node.h"

#include "mpdm/common/error.h"
#include "node_base.h"

namespace mpdm::dds {

struct RoadNode::Impl {
  Impl(const Road& road, std::uint32_t v, const NodeOptions& options)
      : base(options),
        publisher(base.participant(), road, (CheckArgument(v >= 1, "version", "must be >= 1"), v)),
        version(v) {}
  internal::NodeBase base;
  internal::RoadPublisher publisher;
  std::uint32_t version;
};

RoadNode::RoadNode(const Road& road, std::uint32_t version, NodeOptions options)
    : impl_(std::make_unique<Impl>(road, version, options)) {}
RoadNode::~RoadNode() = default;

void RoadNode::Run() {
  Impl& m = *impl_;
  while (m.base.SleepUntil(internal::Now() + 0.5)) {
    m.base.MaybeLog(internal::Now(), [&] {
      return "road: version " + std::to_string(m.version) + " on mpdm/road, " +
             std::to_string(m.publisher.readers()) + " reader(s)";
    });
  }
}

void RoadNode::Stop() { impl_->base.Stop(); }

}  // namespace mpdm::dds
