// The intruder of the security tests (secure_process_test.cc; not installed): a participant that
// tries to inject phantom vehicles and a phantom ego into the planner's inputs and to read its
// decisions, and reports on stdout, as one JSON object, how far it got:
//
//   security_probe --domain N --road SPEC [--security DIR] [--seconds S]
//
//   participant / writers / readers   "ok" or why DDS refused (e.g. "Not Allowed By Security")
//   written                           phantom samples written
//   decisions_read                    decisions received
//
// Phantoms: ego 990000 and vehicles 990001..990003 on lane 2 of the road, 10 Hz. Exit 0 whatever
// DDS refused; 2 on bad arguments.
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "mpdm/dds/convert.h"
#include "mpdm/dds/security.h"
#include "mpdm/dds/sources.h"
#include "mpdm/dds/topics.h"
#include "test_support.h"

namespace mpdm::dds {
namespace {

struct Args {
  int domain = -1;
  std::string road, security;
  double seconds = 5.0;
};

std::optional<Args> Parse(int argc, char** argv) {
  Args a;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i], v = argv[i + 1];
    if (k == "--domain") {
      a.domain = std::atoi(v.c_str());
    } else if (k == "--road") {
      a.road = v;
    } else if (k == "--security") {
      a.security = v;
    } else if (k == "--seconds") {
      a.seconds = std::atof(v.c_str());
    } else {
      return std::nullopt;
    }
  }
  if (argc % 2 == 0 || a.domain < 0 || a.road.empty() || !(a.seconds > 0)) return std::nullopt;
  return a;
}

// Runs `make`; "ok", or the exception's text.
template <class F>
std::string Try(F&& make) {
  try {
    make();
    return "ok";
  } catch (const std::exception& e) {
    return e.what();
  }
}

int Run(const Args& a) {
  UseLoopbackConfigUnlessSet();
  const Road road = LoadRoad(a.road);
  nlohmann::json report = {{"written", 0}, {"decisions_read", 0}};
  std::unique_ptr<Participant> p;
  report["participant"] =
      Try([&] { p = std::make_unique<Participant>(MakeParticipant(a.domain, a.security)); });
  if (!p) {
    std::printf("%s\n", report.dump().c_str());
    return 0;
  }
  const Topic<mpdm_msgs_EgoState> ego_topic(*p, kEgoStateTopic);
  const Topic<mpdm_msgs_TrackedVehicleState> vehicle_topic(*p, kTrackedVehiclesTopic);
  const Topic<mpdm_msgs_PlannerDecision> decision_topic(*p, kPlannerDecisionTopic);
  std::unique_ptr<Writer<mpdm_msgs_EgoState>> ego_writer;
  std::unique_ptr<Writer<mpdm_msgs_TrackedVehicleState>> vehicle_writer;
  std::unique_ptr<Reader<mpdm_msgs_PlannerDecision>> reader;
  report["writers"] = Try([&] {
    ego_writer = std::make_unique<Writer<mpdm_msgs_EgoState>>(*p, ego_topic, StateQos());
    vehicle_writer =
        std::make_unique<Writer<mpdm_msgs_TrackedVehicleState>>(*p, vehicle_topic, StateQos());
  });
  report["readers"] = Try([&] {
    reader = std::make_unique<Reader<mpdm_msgs_PlannerDecision>>(*p, decision_topic,
                                                                 OutputQos(kNoDeadline));
  });
  const WaitSet ws(*p);
  if (reader) ws.Attach(reader->handle(), 1);
  long written = 0, read = 0;
  for (int k = 0; k < static_cast<int>(a.seconds * 10); ++k) {
    const double t = 0.1 * k;
    if (vehicle_writer && ego_writer) {
      for (int i = 1; i <= 3; ++i) {
        vehicle_writer->Write(ToTrackedMsg(testing::OnLane(road, 990000 + i, 2, 100.0 * i, 5, t)));
      }
      ego_writer->Write(ToEgoMsg(testing::OnLane(road, 990000, 2, 20.0, 5, t)));
      written += 4;
    }
    ws.Wait(0.1);
    if (reader) {
      const auto samples = reader->Take();
      for (std::size_t i = 0; i < samples.size(); ++i) read += samples.valid(i) ? 1 : 0;
    }
  }
  report["written"] = written;
  report["decisions_read"] = read;
  std::printf("%s\n", report.dump().c_str());
  return 0;
}

}  // namespace
}  // namespace mpdm::dds

int main(int argc, char** argv) {
  const auto args = mpdm::dds::Parse(argc, argv);
  if (!args) {
    std::fprintf(stderr,
                 "usage: security_probe --domain N --road SPEC [--security DIR] [--seconds S]\n");
    return 2;
  }
  try {
    return mpdm::dds::Run(*args);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "security_probe: %s\n", e.what());
    return 1;
  }
}
