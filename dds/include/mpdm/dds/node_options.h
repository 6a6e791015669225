#pragma once
// What every node of the planner service takes (planner_node.h, sources.h).

#include <functional>
#include <string>

#include "mpdm/dds/topics.h"

namespace mpdm::dds {

struct NodeOptions {
  int domain = 0;  // DDS domain id (0..230 with the loopback configuration's port scheme)
  double state_deadline_s = kDefaultStateDeadlineS;  // offered / requested on the state topics
  // One node's identity directory (security.h, SecurityFilesIn): the node's participant runs DDS
  // Security with it. Empty: plain DDS.
  std::string security_dir;
  double log_interval_s = 1.0;  // one status line per this many seconds (<= 0: none)
  std::function<void(const std::string&)> log;  // where status lines go (empty: nowhere)
};

}  // namespace mpdm::dds
