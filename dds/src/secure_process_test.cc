// DDS Security at the process level (docs/dds.md, "Secure mode"): a secured `mpdm node planner`
// child, this process as its secured source (identity "sim"), and an intruder child
// (security_probe) that injects a phantom ego and phantom vehicles and tries to read the
// decisions. An intruder that got in shows in the planner's own counters (it tracks the two
// vehicles of this scene, five with the phantoms) and in the decisions (their ego); the control
// run with an identity allowed to write shows that it would.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <set>

#include <nlohmann/json.hpp>

#include "mpdm/dds/convert.h"
#include "mpdm/dds/security.h"
#include "mpdm/dds/topics.h"
#include "mpdm/traffic/scenario.h"
#include "test_support.h"

namespace mpdm::dds {
namespace {

namespace fs = std::filesystem;
using testing::Child;
using ::testing::HasSubstr;

constexpr const char* kRoad = "scenario:us101-free";

// What one run gives: the planner's end counters, the intruder's report, the decisions heard.
struct SceneRun {
  nlohmann::json planner, probe;
  std::set<std::int64_t> egos;
  std::set<std::string> policies;  // of the planned decisions
  std::string logs;
};

class SecureProcessTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    UseLoopbackConfigUnlessSet();
    dir_ = new fs::path(fs::temp_directory_path() /
                        ("mpdm_dds_security_test_" + std::to_string(getpid())));
    const std::string cmd = "bash " MPDM_SOURCE_DIR "/scripts/dds_security.sh " + dir_->string() +
                            " --intruders --days 2 > " + dir_->string() + ".log 2>&1";
    script_rc_ = std::system(cmd.c_str());
  }
  static void TearDownTestSuite() {
    std::error_code ec;
    fs::remove_all(*dir_, ec);
    fs::remove(dir_->string() + ".log", ec);
    delete dir_;
  }
  void SetUp() override {
    if (std::string(MPDM_DDS_SECURITY_PLUGIN_DIR).empty()) {
      GTEST_SKIP() << "Cyclone DDS's security plugins were not found at configure time";
    }
    ASSERT_EQ(script_rc_, 0) << "scripts/dds_security.sh failed: see " << dir_->string() << ".log";
  }
  static std::string Identity(const std::string& name) { return (*dir_ / name).string(); }
  static std::string LogFile(const std::string& name) {
    const std::string test = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    return (*dir_ / (test + "_" + name + ".log")).string();
  }

  // Streams the scene (ego 1 and vehicles 2, 3 at 10 Hz) to a secured planner until its first
  // planned decision and 3 s more, with the intruder `probe_security` ("-": none, "": plain DDS)
  // running throughout.
  static SceneRun RunScene(const std::string& probe_security) {
    const int domain = testing::TestDomain(next_slot_++);
    const std::vector<std::string> common = {"--domain", std::to_string(domain), "--road", kRoad};
    std::vector<std::string> planner_args = {"node", "planner",    "--model",
                                             "cv",   "--json",     "--log-interval",
                                             "0.5",  "--security", Identity("planner")};
    planner_args.insert(planner_args.end(), common.begin(), common.end());
    Child planner(MPDM_BINARY, planner_args, LogFile("planner"));
    std::unique_ptr<Child> probe;
    if (probe_security != "-") {
      std::vector<std::string> probe_args = {"--seconds", "8"};
      probe_args.insert(probe_args.end(), common.begin(), common.end());
      if (!probe_security.empty()) {
        probe_args.insert(probe_args.end(), {"--security", Identity(probe_security)});
      }
      probe = std::make_unique<Child>(SECURITY_PROBE, probe_args, LogFile("probe"));
    }

    const Participant p = MakeParticipant(domain, Identity("sim"));
    const Road road = Road::FromSpec(MakeScenario("us101-free").road);
    const testing::SourceEndpoints source(p);
    SceneRun run;
    int planned_at = -1;
    for (int k = 0; k < 150 && (planned_at < 0 || k < planned_at + 30); ++k) {
      const double t = 0.1 * k;
      source.vehicle_writer.Write(ToTrackedMsg(testing::OnLane(road, 2, 2, 140, 25, t)));
      source.vehicle_writer.Write(ToTrackedMsg(testing::OnLane(road, 3, 3, 60, 25, t)));
      source.ego_writer.Write(ToEgoMsg(testing::OnLane(road, 1, 2, 100, 25, t)));
      source.waitset.Wait(0.1);
      const auto samples = source.decisions.Take();
      for (std::size_t i = 0; i < samples.size(); ++i) {
        if (!samples.valid(i)) continue;
        const ReceivedDecision d = FromMsg(samples.sample(i));
        run.egos.insert(d.ego_id);
        if (d.fallback) continue;
        run.policies.insert(d.policy_name + " lane " + std::to_string(d.target_lane));
        if (planned_at < 0) planned_at = k;
      }
    }
    planner.Terminate();
    run.planner = testing::LastJson(planner.Log());
    run.logs = "planner log:\n" + planner.Log();
    if (probe) {
      probe->Wait(20.0);
      run.probe = testing::LastJson(probe->Log());
      run.logs += "\nintruder log:\n" + probe->Log();
    }
    return run;
  }

  // The planner heard this process only: its two vehicles, its ego, nothing dropped.
  static void ExpectUntouched(const SceneRun& run) {
    ASSERT_TRUE(run.planner.contains("vehicles")) << run.logs;
    EXPECT_EQ(run.planner["vehicles"], 2) << run.logs;
    EXPECT_EQ(run.planner["dropped"], 0) << run.logs;
    EXPECT_EQ(run.egos, std::set<std::int64_t>{1}) << run.logs;
    EXPECT_FALSE(run.policies.empty()) << run.logs;
    EXPECT_EQ(run.policies, Baseline().policies) << run.logs;
  }

  // What an intruder that DDS let write (nobody secured listens to it) reports when shut out.
  static void ExpectShutOut(const SceneRun& run) {
    ExpectUntouched(run);
    EXPECT_EQ(run.probe["writers"], "ok") << run.logs;
    EXPECT_GT(run.probe["written"], 0) << run.logs;
    EXPECT_EQ(run.probe["decisions_read"], 0) << run.logs;
  }

  // The run without intruder (once per process).
  static SceneRun& Baseline() {
    static SceneRun baseline = RunScene("-");
    return baseline;
  }

  static inline fs::path* dir_ = nullptr;
  static inline int script_rc_ = -1;
  static inline int next_slot_ = 0;
};

TEST_F(SecureProcessTest, WithoutIntruderThePlannerTracksTheSceneAndPlans) {
  const SceneRun& run = Baseline();
  ASSERT_TRUE(run.planner.contains("vehicles")) << run.logs;
  EXPECT_EQ(run.planner["vehicles"], 2) << run.logs;
  EXPECT_EQ(run.egos, std::set<std::int64_t>{1}) << run.logs;
  EXPECT_FALSE(run.policies.empty()) << run.logs;
}

// The control: an identity whose permissions allow writing states gets its phantoms tracked and
// reads the decisions, so the checks of the intruder tests below can fail.
TEST_F(SecureProcessTest, AnAuthorisedWriterGetsItsPhantomsIn) {
  const SceneRun run = RunScene("replay");
  ASSERT_TRUE(run.planner.contains("vehicles")) << run.logs;
  EXPECT_EQ(run.planner["vehicles"], 5) << run.logs;
  EXPECT_EQ(run.probe["writers"], "ok") << run.logs;
  EXPECT_GT(run.probe["decisions_read"], 0) << run.logs;
}

TEST_F(SecureProcessTest, AParticipantWithoutIdentityNeitherInjectsNorReads) {
  ExpectShutOut(RunScene(""));
}

TEST_F(SecureProcessTest, AnIdentityOfAnotherCaNeitherInjectsNorReads) {
  const SceneRun run = RunScene("outsider");
  EXPECT_EQ(run.probe["participant"], "ok") << run.logs;  // its own CA signed its own files
  ExpectShutOut(run);
}

TEST_F(SecureProcessTest, AReadOnlyIdentityCannotInject) {
  const SceneRun run = RunScene("monitor");
  ExpectUntouched(run);
  EXPECT_THAT(run.probe["writers"].get<std::string>(), HasSubstr("Not Allowed By Security"))
      << run.logs;
  EXPECT_EQ(run.probe["written"], 0) << run.logs;
  // Reading is what its permissions grant.
  EXPECT_GT(run.probe["decisions_read"], 0) << run.logs;
}

TEST_F(SecureProcessTest, ExpiredPermissionsAreRefusedAtTheParticipant) {
  const SceneRun run = RunScene("expired");
  ExpectUntouched(run);
  EXPECT_NE(run.probe["participant"], "ok") << run.logs;
  EXPECT_EQ(run.probe["written"], 0) << run.logs;
  EXPECT_EQ(run.probe["decisions_read"], 0) << run.logs;
}

// The closed loop, every node secured: the planner takes the simulator's road from mpdm/road and
// the simulator's ego follows the planner's decisions.
TEST_F(SecureProcessTest, ASecuredPlannerAndSimRunTheClosedLoop) {
  const std::string domain = std::to_string(testing::TestDomain(next_slot_++));
  Child planner(MPDM_BINARY,
                {"node", "planner", "--model", "cv", "--road", "dds", "--domain", domain,
                 "--security", Identity("planner")},
                LogFile("planner"));
  Child sim(MPDM_BINARY,
            {"node", "sim", "--scenario", "us101-free", "--seconds", "8", "--json", "--domain",
             domain, "--security", Identity("sim")},
            LogFile("sim"));
  ASSERT_EQ(sim.Wait(90.0), 0) << sim.Log() << "\nplanner log:\n" << planner.Log();
  const nlohmann::json metrics = testing::LastJson(sim.Log());
  ASSERT_TRUE(metrics.contains("decisions")) << sim.Log();
  EXPECT_GE(metrics["decisions"], 40) << sim.Log();  // 8 s at 10 Hz, less the planner's start
  EXPECT_EQ(metrics["collisions"], 0) << sim.Log();
  EXPECT_THAT(planner.Log(), HasSubstr("road received on mpdm/road"));
}

TEST_F(SecureProcessTest, ANodeWithMissingFilesSaysWhich) {
  const fs::path partial = *dir_ / "partial";
  fs::create_directories(partial);
  fs::copy_file(*dir_ / "planner" / "cert.pem", partial / "cert.pem",
                fs::copy_options::overwrite_existing);
  Child planner(
      MPDM_BINARY,
      {"node", "planner", "--model", "cv", "--road", kRoad, "--security", partial.string()},
      LogFile("planner"));
  EXPECT_EQ(planner.Wait(10.0), 1);
  const std::string log = planner.Log();
  EXPECT_THAT(log, HasSubstr("missing identity_ca.pem, key.pem, permissions_ca.pem, "
                             "governance.p7s, permissions.p7s"));
  EXPECT_THAT(log, Not(HasSubstr("missing identity_ca.pem, cert.pem")));
}

}  // namespace
}  // namespace mpdm::dds
