// Fault tests of the DDS service at the process level: the real `mpdm node ...` binaries as child
// processes on the loopback configuration, each test on its own domain, every wait bounded.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <sstream>
#include <thread>

#include "mpdm/common/ngsim.h"
#include "mpdm/common/recording.h"
#include "mpdm/dds/convert.h"
#include "mpdm/dds/entities.h"
#include "mpdm/dds/topics.h"
#include "mpdm/traffic/generator.h"
#include "test_support.h"

namespace mpdm::dds {
namespace {

using ::testing::HasSubstr;
using Clock = std::chrono::steady_clock;
using testing::Child;

// A minute of generated traffic as an NGSIM file in a directory of this process (removed at
// exit, with the children's logs), and its longest-lived vehicle as the ego.
struct TestRecording {
  TestRecording()
      : dir(std::filesystem::temp_directory_path() /
            ("mpdm_dds_node_test_" + std::to_string(getpid()))),
        path((dir / "traffic.csv").string()) {
    GeneratorOptions options;
    options.minutes = 1.0;
    options.warmup_s = 40.0;
    options.seed = 3;
    const GeneratedTraffic traffic = GenerateTraffic(MakeScenario("us101-free"), options);
    std::filesystem::create_directories(dir);
    WriteNgsimCsvFile(traffic.table, path);
    std::size_t longest = 0;
    const std::vector<Recording> recordings = LoadRecordings(path);
    for (const Track& t : recordings.front().tracks) {
      if (t.points.size() > longest) {
        longest = t.points.size();
        ego = t.vehicle_id;
      }
    }
  }
  ~TestRecording() {
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
  }
  TestRecording(const TestRecording&) = delete;
  TestRecording& operator=(const TestRecording&) = delete;

  std::filesystem::path dir;
  std::string path;
  std::int64_t ego = 0;
};

const TestRecording& Recorded() {
  static const TestRecording rec;
  return rec;
}

class NodeProcessTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { UseLoopbackConfigUnlessSet(); }

  NodeProcessTest()
      : domain_(testing::TestDomain(next_slot_++)),
        participant_(domain_),
        topic_(participant_, kPlannerDecisionTopic),
        reader_(participant_, topic_, OutputQos(kNoDeadline)),
        waitset_(participant_) {
    waitset_.Attach(reader_.handle(), 1);
    log_dir_ = std::filesystem::path(Recorded().path).parent_path();
  }

  std::string LogFile(const std::string& name) const {
    const std::string test = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    const auto path = log_dir_ / (test + "_" + name + ".log");
    std::filesystem::remove(path);
    return path.string();
  }
  std::vector<std::string> Common() const {
    return {"--domain", std::to_string(domain_), "--log-interval", "0.5"};
  }
  std::unique_ptr<Child> StartPlanner(const std::string& road,
                                      const std::string& log_name = "planner") {
    std::vector<std::string> args = {"node", "planner", "--model", "cv", "--road", road};
    const auto common = Common();
    args.insert(args.end(), common.begin(), common.end());
    return std::make_unique<Child>(MPDM_BINARY, args, LogFile(log_name));
  }
  std::unique_ptr<Child> StartReplay() {
    std::vector<std::string> args = {"node",          "replay", "--recording",
                                     Recorded().path, "--ego",  std::to_string(Recorded().ego),
                                     "--loop"};
    const auto common = Common();
    args.insert(args.end(), common.begin(), common.end());
    return std::make_unique<Child>(MPDM_BINARY, args, LogFile("replay"));
  }

  // Receives decisions until `done` holds for one, at most timeout_s; returns that decision.
  std::optional<ReceivedDecision> WaitFor(
      double timeout_s, const std::function<bool(const ReceivedDecision&)>& done) {
    const auto end = Clock::now() + std::chrono::duration<double>(timeout_s);
    while (Clock::now() < end) {
      waitset_.Wait(0.1);
      const auto samples = reader_.Take();
      for (std::size_t i = 0; i < samples.size(); ++i) {
        if (!samples.valid(i)) continue;
        ReceivedDecision d = FromMsg(samples.sample(i));
        received_.push_back(d);
        if (done(d)) return d;
      }
    }
    return std::nullopt;
  }
  std::optional<ReceivedDecision> WaitForPlanned(double timeout_s) {
    return WaitFor(timeout_s, [](const ReceivedDecision& d) { return !d.fallback; });
  }

  static inline int next_slot_ = 0;  // a fresh domain per test of this process
  int domain_;
  Participant participant_;
  Topic<mpdm_msgs_PlannerDecision> topic_;
  Reader<mpdm_msgs_PlannerDecision> reader_;
  WaitSet waitset_;
  std::filesystem::path log_dir_;
  std::vector<ReceivedDecision> received_;
};

TEST_F(NodeProcessTest, PlannerPublishesDecisionsFromReplay) {
  auto planner = StartPlanner(Recorded().path);
  auto replay = StartReplay();
  int planned = 0;
  const auto fifth = WaitFor(20.0, [&](const ReceivedDecision& d) {
    planned += d.fallback ? 0 : 1;
    return planned >= 5;
  });
  ASSERT_TRUE(fifth.has_value()) << "planner log:\n"
                                 << planner->Log() << "\nreplay log:\n"
                                 << replay->Log();
  EXPECT_EQ(fifth->ego_id, Recorded().ego);
  EXPECT_TRUE(fifth->policy.has_value()) << fifth->policy_name;
  EXPECT_FALSE(fifth->trajectory.empty());
  EXPECT_GT(fifth->evaluations, 0u);
  for (std::size_t i = 1; i < received_.size(); ++i) {
    EXPECT_GT(received_[i].stamp, received_[i - 1].stamp) << "decision " << i;
  }
  // A clean stop on SIGTERM.
  EXPECT_EQ(planner->Terminate(), 0) << planner->Log();
  EXPECT_EQ(replay->Terminate(), 0) << replay->Log();
  EXPECT_THAT(planner->Log(), HasSubstr("planner: cycles"));
}

TEST_F(NodeProcessTest, ReplayKilledAndRestartedThePlannerFallsBackThenResumes) {
  auto planner = StartPlanner(Recorded().path);
  auto replay = StartReplay();
  ASSERT_TRUE(WaitForPlanned(20.0).has_value()) << planner->Log();
  replay->Kill();
  const auto fallback = WaitFor(5.0, [](const ReceivedDecision& d) { return d.fallback; });
  ASSERT_TRUE(fallback.has_value()) << planner->Log();
  EXPECT_THAT(fallback->fallback_reason, HasSubstr("stale"));
  replay = StartReplay();
  EXPECT_TRUE(WaitForPlanned(20.0).has_value()) << planner->Log();
}

TEST_F(NodeProcessTest, PlannerKilledAndRestartedIsRediscoveredAndResumes) {
  auto planner = StartPlanner(Recorded().path);
  auto replay = StartReplay();
  ASSERT_TRUE(WaitForPlanned(20.0).has_value()) << planner->Log();
  planner->Kill();
  // Nothing but what was already in flight arrives from a dead planner.
  WaitFor(0.5, [](const ReceivedDecision&) { return false; });
  const std::size_t before = received_.size();
  EXPECT_FALSE(WaitFor(1.0, [](const ReceivedDecision&) { return true; }).has_value());
  EXPECT_EQ(received_.size(), before);
  planner = StartPlanner(Recorded().path);
  EXPECT_TRUE(WaitForPlanned(20.0).has_value()) << planner->Log();
}

// The test itself is the source: states on the synthetic road of a scenario, a few bad samples,
// then the ego falls silent while the other vehicles go on.
TEST_F(NodeProcessTest, StaleEgoGivesAFlaggedFallbackAndBadSamplesAreCounted) {
  auto planner = StartPlanner("scenario:us101-free");
  const Road road = Road::FromSpec(MakeScenario("us101-free").road);
  const Topic<mpdm_msgs_EgoState> ego_topic(participant_, kEgoStateTopic);
  const Topic<mpdm_msgs_TrackedVehicleState> vehicle_topic(participant_, kTrackedVehiclesTopic);
  const Writer<mpdm_msgs_EgoState> ego_writer(participant_, ego_topic, StateQos());
  const Writer<mpdm_msgs_TrackedVehicleState> vehicle_writer(participant_, vehicle_topic,
                                                             StateQos());
  const auto state = [&](std::int64_t id, int lane, double s0, double t) {
    return testing::OnLane(road, id, lane, s0, 25.0, t);
  };
  const auto frame = [&](int k, bool with_ego) {
    const double t = 0.1 * k;
    vehicle_writer.Write(ToTrackedMsg(state(2, 2, 140, t)));
    vehicle_writer.Write(ToTrackedMsg(state(3, 3, 60, t)));
    if (with_ego) ego_writer.Write(ToEgoMsg(state(1, 2, 100, t)));
  };
  // Wait for the planner to come up (its first decision) while streaming frames.
  int k = 0;
  std::optional<ReceivedDecision> first;
  for (; k < 150 && !first; ++k) {
    frame(k, true);
    first = WaitFor(0.1, [](const ReceivedDecision& d) { return !d.fallback; });
  }
  ASSERT_TRUE(first.has_value()) << planner->Log();
  StateSample bad = state(4, 2, 10, 0.1 * k);
  bad.state.y = std::numeric_limits<double>::quiet_NaN();
  vehicle_writer.Write(ToTrackedMsg(bad));
  StateSample unknown_lane = state(5, 2, 10, 0.1 * k);
  unknown_lane.lane_id = 17;  // no such lane on this road
  vehicle_writer.Write(ToTrackedMsg(unknown_lane));
  StateSample fast = state(6, 2, 10, 0.1 * k);
  fast.state.speed = 1e6;
  vehicle_writer.Write(ToTrackedMsg(fast));

  std::optional<ReceivedDecision> fallback;
  for (const int end = k + 30; k < end && !fallback; ++k) {
    frame(k, false);
    fallback = WaitFor(0.1, [](const ReceivedDecision& d) { return d.fallback; });
  }
  ASSERT_TRUE(fallback.has_value()) << planner->Log();
  EXPECT_THAT(fallback->fallback_reason, HasSubstr("ego stale"));
  EXPECT_EQ(fallback->ego_id, 1);
  EXPECT_EQ(planner->Terminate(), 0);
  const std::string log = planner->Log();
  EXPECT_THAT(log, HasSubstr("non_finite=1"));
  EXPECT_THAT(log, HasSubstr("unknown_lane=1"));
  EXPECT_THAT(log, HasSubstr("absurd_speed=1"));
}

// The planner takes the road from the source: it waits for one (saying so), then plans on the
// replay's road, which the replay publishes.
TEST_F(NodeProcessTest, APlannerOnTheRoadTopicWaitsThenPlansOnTheReplaysRoad) {
  auto planner = StartPlanner("dds");
  for (int i = 0; i < 50 && planner->Log().find("waiting for the road") == std::string::npos; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_THAT(planner->Log(), HasSubstr("waiting for the road on mpdm/road"));
  auto replay = StartReplay();
  ASSERT_TRUE(WaitForPlanned(20.0).has_value()) << planner->Log();
  EXPECT_THAT(planner->Log(), HasSubstr("road received on mpdm/road: version 1"));
}

// A planner that starts after the source still gets its road (transient-local), and follows the
// source onto another road: a 3-lane road replaces US-101's (5 lanes and 3 ramps), and the
// decisions are planned on it (target lanes 1..3, the ego on lane 3 of the new road).
TEST_F(NodeProcessTest, ALatePlannerGetsTheRoadAndFollowsARoadChange) {
  const Road five = Road::FromSpec(MakeScenario("us101-free").road);
  SyntheticRoadSpec spec;
  spec.main_lanes = 3;
  spec.length = 3000;
  spec.curvature = 2e-4;
  const Road three = Road::FromSpec(spec);
  const Topic<mpdm_msgs_RoadDescription> road_topic(participant_, kRoadTopic);
  const Writer<mpdm_msgs_RoadDescription> road_writer(participant_, road_topic, RoadQos());
  const testing::SourceEndpoints source(participant_);
  road_writer.Write(RoadMessage(five, 1).msg());
  auto planner = StartPlanner("dds");  // after the road was written
  const auto stream = [&](const Road& road, int lane, int& k, int frames,
                          const std::function<bool(const ReceivedDecision&)>& done) {
    std::optional<ReceivedDecision> got;
    for (const int end = k + frames; k < end && !got; ++k) {
      const double t = 0.1 * k;
      source.vehicle_writer.Write(ToTrackedMsg(testing::OnLane(road, 2, lane, 160, 25, t)));
      source.ego_writer.Write(ToEgoMsg(testing::OnLane(road, 1, lane, 100, 25, t)));
      got = WaitFor(0.1, done);
    }
    return got;
  };
  int k = 0;
  const auto planned = [](const ReceivedDecision& d) { return !d.fallback; };
  ASSERT_TRUE(stream(five, 4, k, 150, planned).has_value()) << planner->Log();
  EXPECT_THAT(planner->Log(), HasSubstr("road received on mpdm/road: version 1, 8 lanes"));

  road_writer.Write(RoadMessage(three, 2).msg());
  const auto on_three = stream(three, 3, k, 150, [&](const ReceivedDecision& d) {
    return !d.fallback && planner->Log().find("road changed") != std::string::npos;
  });
  ASSERT_TRUE(on_three.has_value()) << planner->Log();
  EXPECT_THAT(planner->Log(), HasSubstr("road changed on mpdm/road: version 2, 3 lanes"));
  // The next decisions are planned on the 3-lane road.
  int checked = 0;
  stream(three, 3, k, 20, [&](const ReceivedDecision& d) {
    if (!d.fallback) {
      EXPECT_GE(d.target_lane, 1);
      EXPECT_LE(d.target_lane, 3);
      ++checked;
    }
    return false;
  });
  EXPECT_GT(checked, 0);
  // A malformed road is refused and the current one kept.
  const RoadMessage bad_source(three, 3);  // the copy below points into it
  mpdm_msgs_RoadDescription bad = bad_source.msg();
  bad.reference._length = 1;
  road_writer.Write(bad);
  EXPECT_TRUE(stream(three, 3, k, 50,
                     [&](const ReceivedDecision& d) {
                       return !d.fallback &&
                              planner->Log().find("road refused") != std::string::npos;
                     })
                  .has_value())
      << planner->Log();
  EXPECT_THAT(planner->Log(), HasSubstr("reference has 1 points"));
  EXPECT_EQ(planner->Terminate(), 0);
}

// A map publisher for sources that do not publish their road: the planner on --road dds plans on
// the road `mpdm node road` publishes.
TEST_F(NodeProcessTest, TheRoadNodeGivesAPlannerItsRoad) {
  std::vector<std::string> args = {"node",      "road", "--road", "scenario:us101-free",
                                   "--version", "4"};
  const auto common = Common();
  args.insert(args.end(), common.begin(), common.end());
  Child road_node(MPDM_BINARY, args, LogFile("road"));
  auto planner = StartPlanner("dds");
  const Road road = Road::FromSpec(MakeScenario("us101-free").road);
  const testing::SourceEndpoints source(participant_);
  std::optional<ReceivedDecision> planned;
  for (int k = 0; k < 150 && !planned; ++k) {
    source.ego_writer.Write(ToEgoMsg(testing::OnLane(road, 1, 2, 100, 25, 0.1 * k)));
    planned = WaitFor(0.1, [](const ReceivedDecision& d) { return !d.fallback; });
  }
  ASSERT_TRUE(planned.has_value()) << planner->Log() << "\nroad node log:\n" << road_node.Log();
  EXPECT_THAT(planner->Log(), HasSubstr("road received on mpdm/road: version 4, 8 lanes"));
  EXPECT_EQ(road_node.Terminate(), 0) << road_node.Log();
}

// A source offering a longer state deadline than the planner requests is not matched by DDS, which
// says nothing: the planner must say it, naming the topic and the policy; a planner still waiting
// for its road (--road dds) too.
TEST_F(NodeProcessTest, ADeadlineMismatchIsLoggedNotSilent) {
  auto planner = StartPlanner("scenario:us101-free");  // requests the default 0.3 s
  auto waiting = StartPlanner("dds", "waiting_planner");
  const Road road = Road::FromSpec(MakeScenario("us101-free").road);
  const Topic<mpdm_msgs_EgoState> ego_topic(participant_, kEgoStateTopic);
  const Writer<mpdm_msgs_EgoState> lax_writer(participant_, ego_topic, StateQos(1.0));
  const auto told = [](const Child& c) {
    return c.Log().find("QoS mismatch") != std::string::npos;
  };
  for (int k = 0; k < 100 && !(told(*planner) && told(*waiting)); ++k) {
    lax_writer.Write(ToEgoMsg(testing::OnLane(road, 1, 2, 100, 25, 0.1 * k)));
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  for (const Child* c : {planner.get(), waiting.get()}) {
    EXPECT_THAT(c->Log(), HasSubstr("QoS mismatch on mpdm/ego_state"));
    EXPECT_THAT(c->Log(), HasSubstr("policy DEADLINE"));
  }
  EXPECT_THAT(waiting->Log(), HasSubstr("waiting for the road"));
  EXPECT_EQ(lax_writer.MatchedReaders(), 0);
  // The writer sees the refusal too.
  EXPECT_GT(lax_writer.TakeIncompatibleQos().total, 0u);
  EXPECT_EQ(lax_writer.TakeIncompatibleQos().policy, "DEADLINE");
  EXPECT_EQ(planner->Terminate(), 0);
  EXPECT_EQ(waiting->Terminate(), 0);
}

}  // namespace
}  // namespace mpdm::dds
