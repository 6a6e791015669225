#pragma once
// A map publisher: one road on mpdm/road (RoadQos, transient-local) for as long as it runs, so
// that planners on `--road dds` get it whenever they start; for a stack whose sources do not
// publish their road (the replay and the simulator do). `mpdm node road` runs it.

#include <cstdint>
#include <memory>

#include "mpdm/common/road.h"
#include "mpdm/dds/node_options.h"

namespace mpdm::dds {

class RoadNode {
 public:
  // Publishes `road` as `version` (>= 1; the planners log it with the road they take) on
  // options.domain. Throws DdsError, std::invalid_argument (version 0).
  RoadNode(const Road& road, std::uint32_t version, NodeOptions options);
  ~RoadNode();
  RoadNode(const RoadNode&) = delete;
  RoadNode& operator=(const RoadNode&) = delete;

  // Blocks until Stop(), logging the planners (readers) it reaches once per log interval.
  void Run();
  void Stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mpdm::dds
