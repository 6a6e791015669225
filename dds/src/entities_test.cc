#include "mpdm/dds/entities.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "mpdm/dds/topics.h"
#include "test_support.h"

namespace mpdm::dds {
namespace {

using ::testing::HasSubstr;

class EntitiesTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { UseLoopbackConfigUnlessSet(); }
};

mpdm_msgs_TrackedVehicleState Vehicle(std::int64_t id, double stamp) {
  mpdm_msgs_TrackedVehicleState m{};
  m.vehicle_id = id;
  m.stamp = stamp;
  m.pose = {10.0 * static_cast<double>(id), -1.8, 0.01};
  m.speed = 25;
  m.length = 4.5;
  m.width = 1.8;
  m.lane_id = 2;
  return m;
}

// Waits (bounded) until the reader has data.
void WaitForData(const Participant& p, dds_entity_t reader) {
  const WaitSet ws(p);
  ws.Attach(reader, 7);
  const auto tokens = ws.Wait(5.0);
  ASSERT_EQ(tokens.size(), 1u) << "no data within 5 s";
}

TEST_F(EntitiesTest, KeyedSampleRoundTripKeepsTheLastPerKey) {
  const Participant p(testing::TestDomain(0));
  const Topic<mpdm_msgs_TrackedVehicleState> topic(p, kTrackedVehiclesTopic);
  const Writer<mpdm_msgs_TrackedVehicleState> writer(p, topic, StateQos());
  const Reader<mpdm_msgs_TrackedVehicleState> reader(p, topic, StateQos());
  writer.Write(Vehicle(7, 1.0));
  writer.Write(Vehicle(7, 1.1));  // replaces 1.0: keep-last-1 per vehicle
  writer.Write(Vehicle(8, 1.0));
  WaitForData(p, reader.handle());

  const LoanedSamples<mpdm_msgs_TrackedVehicleState> samples = reader.Take();
  ASSERT_EQ(samples.size(), 2u);
  std::map<std::int64_t, double> stamps;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    ASSERT_TRUE(samples.valid(i));
    stamps[samples.sample(i).vehicle_id] = samples.sample(i).stamp;
    EXPECT_EQ(samples.sample(i).lane_id, 2);
    EXPECT_EQ(samples.info(i).publication_handle, samples.info(0).publication_handle);
  }
  EXPECT_EQ(stamps, (std::map<std::int64_t, double>{{7, 1.1}, {8, 1.0}}));
  EXPECT_EQ(reader.Take().size(), 0u);  // taken
}

TEST_F(EntitiesTest, ReadLeavesSamplesAndSequencesSurviveTheTrip) {
  const Participant p(testing::TestDomain(1));
  const Topic<mpdm_msgs_BehaviorPrediction> topic(p, kBehaviorPredictionTopic);
  const Writer<mpdm_msgs_BehaviorPrediction> writer(p, topic, OutputQos());
  const Reader<mpdm_msgs_BehaviorPrediction> reader(p, topic, OutputQos(kNoDeadline));
  std::vector<mpdm_msgs_VehicleBehavior> v = {{3, 0.7, 0.2, 0.1, mpdm_msgs_SOURCE_MODEL},
                                              {4, 1.0, 0.0, 0.0, mpdm_msgs_SOURCE_PRIOR}};
  std::string model = "vbin";
  mpdm_msgs_BehaviorPrediction m{};
  m.ego_id = 1;
  m.stamp = 2.5;
  m.model = model.data();
  m.vehicles = {2, 2, v.data(), false};
  writer.Write(m);
  WaitForData(p, reader.handle());
  {
    const auto samples = reader.Read();
    ASSERT_EQ(samples.size(), 1u);
    const mpdm_msgs_BehaviorPrediction& got = samples.sample(0);
    EXPECT_STREQ(got.model, "vbin");
    ASSERT_EQ(got.vehicles._length, 2u);
    EXPECT_EQ(got.vehicles._buffer[1].vehicle_id, 4);
    EXPECT_EQ(got.vehicles._buffer[1].source, mpdm_msgs_SOURCE_PRIOR);
    EXPECT_DOUBLE_EQ(got.vehicles._buffer[0].p_change_left, 0.2);
  }
  EXPECT_EQ(reader.Read().size(), 1u);  // still there
  EXPECT_EQ(reader.Take().size(), 1u);
  EXPECT_EQ(reader.Take().size(), 0u);
}

TEST_F(EntitiesTest, DeadlineMissedFiresWhenTheWriterStops) {
  const Participant p(testing::TestDomain(2));
  const Topic<mpdm_msgs_EgoState> topic(p, kEgoStateTopic);
  const Reader<mpdm_msgs_EgoState> reader(p, topic, StateQos(0.1));
  {
    const Writer<mpdm_msgs_EgoState> writer(p, topic, StateQos(0.1));
    mpdm_msgs_EgoState m{};
    m.ego_id = 5;
    m.speed = 20;
    m.length = 4.5;
    m.width = 1.8;
    // Writing every 20 ms meets a 100 ms deadline.
    for (int i = 0; i < 10; ++i) {
      m.stamp = 0.1 * i;
      writer.Write(m);
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    EXPECT_EQ(reader.TakeDeadlineMissed().total, 0u);
    // The writer stays alive but silent: the reader's requested deadline fires, waking a wait set.
    const WaitSet ws(p);
    ws.Attach(reader.handle(), 3);
    reader.Take();  // clear data-available so that only the deadline can wake the wait
    bool missed = false;
    for (int i = 0; i < 20 && !missed; ++i) {
      ws.Wait(0.25);
      missed = reader.TakeDeadlineMissed().total > 0;
    }
    EXPECT_TRUE(missed);
  }
}

TEST_F(EntitiesTest, GuardConditionWakesAWaitFromAnotherThread) {
  const Participant p(testing::TestDomain(3));
  const GuardCondition stop(p);
  const WaitSet ws(p);
  ws.Attach(stop.handle(), 42);
  EXPECT_FALSE(stop.triggered());
  std::thread t([&] { stop.Trigger(); });
  const auto tokens = ws.Wait(10.0);
  t.join();
  ASSERT_EQ(tokens.size(), 1u);
  EXPECT_EQ(tokens[0], 42);
  EXPECT_TRUE(stop.triggered());
  stop.Reset();
  EXPECT_TRUE(ws.Wait(0.0).empty());
}

TEST_F(EntitiesTest, FailuresBecomeErrorsNamingTheCall) {
  const Participant p(testing::TestDomain(4));
  try {
    const Topic<mpdm_msgs_EgoState> topic(p, "not a topic name!");
    FAIL() << "no error";
  } catch (const DdsError& e) {
    EXPECT_THAT(e.what(), HasSubstr("dds_create_topic(not a topic name!): "));
    EXPECT_LT(e.code(), 0);
  }
  EXPECT_THROW(Check(DDS_RETCODE_BAD_PARAMETER, "dds_x"), DdsError);
  try {
    Check(DDS_RETCODE_BAD_PARAMETER, "dds_x");
  } catch (const DdsError& e) {
    EXPECT_EQ(std::string(e.what()),
              std::string("dds_x: ") + dds_strretcode(DDS_RETCODE_BAD_PARAMETER));
  }
  EXPECT_EQ(Check(3, "dds_y"), 3);
}

TEST_F(EntitiesTest, QosPreconditions) {
  EXPECT_THROW(Qos().KeepLast(0), std::invalid_argument);
  EXPECT_THROW(Qos().Deadline(0), std::invalid_argument);
  EXPECT_THROW(ToDuration(-1), std::invalid_argument);
  EXPECT_EQ(ToDuration(1e12), DDS_INFINITY);
  EXPECT_EQ(ToDuration(0.25), DDS_MSECS(250));
}

TEST_F(EntitiesTest, BadConfigurationIsAnError) {
  EXPECT_THROW(Participant(testing::TestDomain(5), "<CycloneDDS><Nonsense/></CycloneDDS>"),
               DdsError);
}

}  // namespace
}  // namespace mpdm::dds
