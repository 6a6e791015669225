#include "mpdm/common/highd.h"

#include <unistd.h>
#include <zlib.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <tuple>

#include <gtest/gtest.h>

#include "mpdm/common/error.h"
#include "mpdm/common/recording.h"

namespace mpdm {
namespace {

namespace fs = std::filesystem;

// Hand-made highD recording: upper markings 2, 6, 10 (lanes of direction 1, towards -x), lower
// markings 14, 18, 22 (direction 2, towards +x). The median lies between y = 10 and y = 14, so
// lane 1 is y 6..10 upwards of it and y 14..18 below it.
constexpr char kMetaHeader[] =
    "id,frameRate,locationId,speedLimit,month,weekDay,startTime,duration,totalDrivenDistance,"
    "totalDrivenTime,numVehicles,numCars,numTrucks,upperLaneMarkings,lowerLaneMarkings\n";
constexpr char kTracksMetaHeader[] =
    "id,width,height,initialFrame,finalFrame,numFrames,class,drivingDirection,traveledDistance,"
    "minXVelocity,maxXVelocity,meanXVelocity,minDHW,minTHW,minTTC,numLaneChanges\n";
constexpr char kTracksHeader[] =
    "frame,id,x,y,width,height,xVelocity,yVelocity,xAcceleration,yAcceleration,"
    "frontSightDistance,backSightDistance,dhw,thw,ttc,precedingXVelocity,precedingId,followingId,"
    "leftPrecedingId,leftAlongsideId,leftFollowingId,rightPrecedingId,rightAlongsideId,"
    "rightFollowingId,laneId\n";

struct Motion {
  double x, y, vx, vy, ax, ay;  // of the bounding-box CENTRE, image axes
};

class HighDFiles {
 public:
  explicit HighDFiles(double frame_rate = 5.0) : frame_rate_(frame_rate) {
    dir_ = fs::path(::testing::TempDir()) /
           ("highd_test_" + std::to_string(::getpid()) + "_" + std::to_string(counter_++));
    fs::create_directories(dir_);
  }
  ~HighDFiles() { fs::remove_all(dir_); }

  // A vehicle of length 4 m and width 2 m on file frames [first, last], centre at motion(t).
  HighDFiles& Vehicle(int id, int direction, int first, int last,
                      const std::function<Motion(double)>& motion, const char* cls = "Car") {
    meta_ << id << ",4.00,2.00," << first << "," << last << "," << (last - first + 1) << "," << cls
          << "," << direction << ",0,0,0,0,-1,-1,-1,0\n";
    for (int f = first; f <= last; ++f) {
      const Motion m = motion((f - 1) / frame_rate_);
      tracks_.precision(10);
      tracks_ << f << "," << id << "," << m.x - 2.0 << "," << m.y - 1.0 << ",4.00,2.00," << m.vx
              << "," << m.vy << "," << m.ax << "," << m.ay << ",0,0,0,0,0,0,0,0,0,0,0,0,0,0,1\n";
    }
    return *this;
  }

  // Writes the three files; returns the tracks path.
  std::string Write(bool gzip = false, const std::string& meta_row = "") {
    std::ofstream(dir_ / "07_recordingMeta.csv")
        << kMetaHeader
        << (meta_row.empty()
                ? "7," + Number(frame_rate_) + ",4,-1.00,,,,60,0,0,2,2,0,2;6;10,14;18;22\n"
                : meta_row);
    std::ofstream(dir_ / "07_tracksMeta.csv") << kTracksMetaHeader << meta_.str();
    const std::string body = std::string(kTracksHeader) + tracks_.str();
    if (!gzip) {
      std::ofstream(dir_ / "07_tracks.csv") << body;
      return (dir_ / "07_tracks.csv").string();
    }
    const std::string path = (dir_ / "07_tracks.csv.gz").string();
    gzFile f = gzopen(path.c_str(), "wb");
    gzwrite(f, body.data(), static_cast<unsigned>(body.size()));
    gzclose(f);
    return path;
  }
  fs::path dir() const { return dir_; }

 private:
  static std::string Number(double v) {
    std::ostringstream s;
    s << v;
    return s.str();
  }
  static inline int counter_ = 0;
  double frame_rate_;
  fs::path dir_;
  std::ostringstream meta_, tracks_;
};

// Uniformly accelerated motion along x in lane `y` (image axes), vx = v0 + a t.
std::function<Motion(double)> Accelerating(double x0, double y, double v0, double a) {
  return [=](double t) { return Motion{x0 + v0 * t + 0.5 * a * t * t, y, v0 + a * t, 0, a, 0}; };
}

const Recording& Direction(const std::vector<Recording>& recs, int direction) {
  for (const Recording& r : recs) {
    if (r.driving_direction == direction) return r;
  }
  throw std::runtime_error("no recording of direction " + std::to_string(direction));
}

TEST(HighDTest, LoadRecordingsTellsHighDFromTheHeaderAndSplitsTheDirections) {
  HighDFiles files;
  files.Vehicle(1, 2, 1, 26, Accelerating(50, 16, 20, 0))
      .Vehicle(2, 1, 1, 26, Accelerating(350, 8, -30, 0), "Truck");
  const std::vector<Recording> recs = LoadRecordings(files.Write());
  ASSERT_EQ(recs.size(), 2u);
  EXPECT_EQ(recs[0].driving_direction, 1);
  EXPECT_EQ(recs[1].driving_direction, 2);
  for (const Recording& r : recs) {
    EXPECT_EQ(r.format, RecordingFormat::kHighD);
    EXPECT_EQ(r.location, "highd-4");
    EXPECT_EQ(r.rows, 26u);
    EXPECT_DOUBLE_EQ(r.source_frame_rate, 5.0);
    ASSERT_EQ(r.tracks.size(), 1u);
    ASSERT_EQ(r.road.lanes().size(), 2u);
  }
  EXPECT_EQ(Direction(recs, 1).tracks[0].vehicle_class, 3);
  EXPECT_EQ(Direction(recs, 2).tracks[0].vehicle_class, 2);
  EXPECT_DOUBLE_EQ(Direction(recs, 2).tracks[0].length, 4.0);
  EXPECT_DOUBLE_EQ(Direction(recs, 2).tracks[0].width, 2.0);
}

TEST(HighDTest, EachDirectionDrivesAlongPlusXWithLaneOneNextToTheMedian) {
  HighDFiles files;
  // Direction 2 in lower lane 1 (centre y 16), direction 1 in upper lane 2 (centre y 4).
  files.Vehicle(1, 2, 1, 26, Accelerating(50, 16, 20, 0))
      .Vehicle(2, 1, 1, 26, Accelerating(350, 4, -30, 0));
  const std::vector<Recording> recs = LoadRecordings(files.Write());
  // Image x spans the boxes: [48 - 0, ...]; both directions measure s from their own entry.
  const Recording& lower = Direction(recs, 2);
  const Recording& upper = Direction(recs, 1);
  const TrackPoint& a = lower.tracks[0].points.front();
  const TrackPoint& b = upper.tracks[0].points.front();
  EXPECT_NEAR(a.vx, 20.0, 1e-9);
  EXPECT_NEAR(b.vx, 30.0, 1e-9);  // drives towards -x in the image, +x on its road
  EXPECT_NEAR(a.vy, 0.0, 1e-9);
  EXPECT_NEAR(a.heading, 0.0, 1e-9);
  EXPECT_NEAR(b.heading, 0.0, 1e-9);
  EXPECT_EQ(a.lane_id, 1);
  EXPECT_EQ(b.lane_id, 2);
  // d: distance from the median marking, negative (the road lies to the right of it).
  EXPECT_NEAR(a.y, 14.0 - 16.0, 1e-9);
  EXPECT_NEAR(b.y, 4.0 - 10.0, 1e-9);
  // Lane geometry: lane 1 centred 2 m right of the median marking, 4 m wide, in both.
  for (const Recording* r : {&lower, &upper}) {
    EXPECT_NEAR(r->road.lane(1).centre_offset(0.0), -2.0, 1e-12);
    EXPECT_NEAR(r->road.lane(2).centre_offset(0.0), -6.0, 1e-12);
    EXPECT_NEAR(r->road.lane(1).width(0.0), 4.0, 1e-12);
    EXPECT_EQ(r->road.LeftOf(2, 10.0), 1);
  }
  // s grows along the travel of each and starts where the recording's boxes start.
  const double x_lo = 48.0 - 0.0;  // vehicle 1's first box corner
  EXPECT_NEAR(a.x, 50.0 - x_lo, 1e-9);
  EXPECT_GT(upper.tracks[0].points.back().x, b.x);
}

TEST(HighDTest, ResamplingTo10HzIsExactForAcceleratedMotionAtAnyFrameRate) {
  for (const double rate : {5.0, 25.0}) {
    HighDFiles files(rate);
    const int frames = static_cast<int>(rate * 3) + 1;  // 3 s
    const auto motion = Accelerating(60, 16, 15, 1.5);
    files.Vehicle(1, 2, 1, frames, motion);
    const Recording rec = LoadRecordings(files.Write()).at(0);
    const Track& t = rec.tracks.at(0);
    ASSERT_EQ(t.points.size(), 31u) << rate;  // t = 0.0 .. 3.0 s at 0.1 s
    EXPECT_EQ(t.first_frame(), 1);
    EXPECT_EQ(t.last_frame(), 31);
    const double x_lo = 60.0 - 2.0;
    for (const TrackPoint& p : t.points) {
      const double time = (p.frame - 1) * 0.1;
      const Motion m = motion(time);
      EXPECT_NEAR(p.x, m.x - x_lo, 1e-6) << rate << " Hz, t " << time;
      EXPECT_NEAR(p.vx, m.vx, 1e-6) << rate << " Hz, t " << time;
      EXPECT_NEAR(p.ax, 1.5, 1e-9);
    }
  }
}

TEST(HighDTest, LateralMotionMapsToTheLeftOfTravelInBothDirections) {
  // Both vehicles move towards the median at 1 m/s: a change to lane 1, i.e. to the left.
  HighDFiles files;
  files
      .Vehicle(1, 2, 1, 51,
               [](double t) {
                 return Motion{
                     50 + 20 * t, std::max(16.0, 21.05 - 1.0 * t), 20, t < 5 ? -1.0 : 0.0, 0, 0};
               })
      .Vehicle(2, 1, 1, 51, [](double t) {
        return Motion{400 - 30 * t, std::min(8.0, 2.95 + 1.0 * t), -30, t < 5 ? 1.0 : 0.0, 0, 0};
      });
  const std::vector<Recording> recs = LoadRecordings(files.Write());
  for (const Recording& rec : recs) {
    const Track& t = rec.tracks.at(0);
    EXPECT_NEAR(t.points[5].vy, 1.0, 1e-9) << rec.driving_direction;  // to the left
    EXPECT_GT(t.points[5].heading, 0.0);
    EXPECT_EQ(t.points.front().lane_id, 2);
    EXPECT_EQ(t.points.back().lane_id, 1);
    const std::vector<LaneCrossing> crossings = FindLaneCrossings(rec);
    ASSERT_EQ(crossings.size(), 1u) << rec.driving_direction;
    EXPECT_TRUE(crossings[0].left());
    // The centre crosses the marking 18 (resp. 6) at t = 3.05 s: first in lane 1 at 10 Hz
    // frame 32 (t = 3.1 s).
    EXPECT_EQ(crossings[0].frame, 32) << rec.driving_direction;
  }
}

TEST(HighDTest, AGapInTheFileFramesStartsANewSegment) {
  HighDFiles files;
  const auto motion = Accelerating(60, 16, 20, 0);
  files.Vehicle(1, 2, 1, 5, motion);
  // The same vehicle resumes at file frame 9 (frames 6-8 missing): continue it by hand.
  const std::string path = files.Write();
  {
    std::ofstream out(path, std::ios::app);
    for (int f = 9; f <= 12; ++f) {
      const Motion m = motion((f - 1) / 5.0);
      out << f << ",1," << m.x - 2 << "," << m.y - 1 << ",4,2," << m.vx
          << ",0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,1\n";
    }
  }
  // tracksMeta must cover the new frames.
  std::string meta =
      std::string(kTracksMetaHeader) + "1,4.00,2.00,1,12,9,Car,2,0,0,0,0,-1,-1,-1,0\n";
  std::ofstream(files.dir() / "07_tracksMeta.csv") << meta;
  const Recording rec = LoadRecordings(path).at(0);
  ASSERT_EQ(rec.tracks.size(), 2u);
  EXPECT_EQ(rec.tracks[0].segment, 0);
  EXPECT_EQ(rec.tracks[1].segment, 1);
  EXPECT_EQ(rec.tracks[0].last_frame(), 9);    // file frame 5 = 0.8 s = 10 Hz frame 9
  EXPECT_EQ(rec.tracks[1].first_frame(), 17);  // file frame 9 = 1.6 s
  EXPECT_EQ(rec.rows, 9u);
}

TEST(HighDTest, GzipTracksReadLikePlainOnes) {
  HighDFiles plain, gz;
  for (HighDFiles* f : {&plain, &gz}) f->Vehicle(1, 2, 1, 20, Accelerating(70, 20, 25, -0.5));
  const Recording a = LoadRecordings(plain.Write()).at(0);
  const std::string gz_path = gz.Write(true);
  const Recording b = LoadRecordings(gz_path).at(0);
  ASSERT_EQ(a.tracks[0].points.size(), b.tracks[0].points.size());
  for (std::size_t i = 0; i < a.tracks[0].points.size(); ++i) {
    EXPECT_EQ(a.tracks[0].points[i].x, b.tracks[0].points[i].x);
  }
  EXPECT_EQ(HighDRecordingMetaPath(gz_path), (gz.dir() / "07_recordingMeta.csv").string());
}

// ---- Bad input ------------------------------------------------------------------------------

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(HighDTest, ParserErrorsNameFileAndLine) {
  const std::string h = "frame,id,x,y,width,height,xVelocity,yVelocity\n";
  const auto tracks = [&](const std::string& body) {
    return ErrorOf([&] { ParseHighDTracks(h + body, "t.csv"); });
  };
  EXPECT_EQ(tracks("1,1,0,0,4,2,1,0\n1,1,0,0,4,2\n"), "t.csv:3: 6 fields, the header has 8");
  EXPECT_EQ(tracks("1,1,abc,0,4,2,1,0\n"), "t.csv:2: column x: not a number: 'abc'");
  EXPECT_EQ(tracks("1,1,nan,0,4,2,1,0\n"), "t.csv:2: column x: not finite: 'nan'");
  EXPECT_EQ(tracks("1,1,0,0,0,2,1,0\n"), "t.csv:2: column width: must be positive, got 0");
  EXPECT_EQ(tracks("1,1,1e300,0,4,2,1,0\n"),
            "t.csv:2: column x: 1e+300 is outside [-100000, 100000]");
  EXPECT_EQ(tracks("1,1,0,0,4,200,1,0\n"), "t.csv:2: column height: 200 m is not a vehicle");
  EXPECT_EQ(tracks("1.5,1,0,0,4,2,1,0\n"), "t.csv:2: column frame: not an integer: '1.5'");
  EXPECT_EQ(tracks("2,1,0,0,4,2,1,0\n1,1,0,0,4,2,1,0\n\n2,1,0,0,4,2,1,0\n"),
            "t.csv:5: duplicate row for id 1 frame 2 (first at line 2)");
  EXPECT_EQ(ErrorOf([] { ParseHighDTracks("frame,id,x\n1,1,0\n", "t.csv"); }),
            "t.csv:1: no column 'y'");
  EXPECT_EQ(ErrorOf([] { ParseHighDTracks("", "t.csv"); }), "t.csv: empty file (no header)");
  // Out of order rows are sorted, not refused.
  const auto rows = ParseHighDTracks(h + "2,1,0,0,4,2,1,0\n1,1,0,0,4,2,1,0\n", "t.csv");
  EXPECT_EQ(rows[0].frame, 1);

  const std::string mh = "id,width,height,initialFrame,finalFrame,class,drivingDirection\n";
  const auto meta = [&](const std::string& body) {
    return ErrorOf([&] { ParseHighDTracksMeta(mh + body, "m.csv"); });
  };
  EXPECT_EQ(meta("1,4,2,1,9,Bus,1\n"), "m.csv:2: column class: unknown class 'Bus' (Car or Truck)");
  EXPECT_EQ(meta("1,4,2,1,9,Car,3\n"), "m.csv:2: column drivingDirection: 3 is outside [1, 2]");
  EXPECT_EQ(meta("1,4,2,9,1,Car,1\n"), "m.csv:2: column finalFrame: 1 is outside [9, 100000000]");
  EXPECT_EQ(meta("2,4,2,1,9,Car,1\n1,4,2,1,9,Car,1\n2,4,2,1,9,Car,1\n"),
            "m.csv:4: duplicate id 2 (first at line 2)");

  const std::string rh = "id,frameRate,upperLaneMarkings,lowerLaneMarkings\n";
  const auto rec = [&](const std::string& body) {
    return ErrorOf([&] { ParseHighDRecordingMeta(rh + body, "r.csv"); });
  };
  EXPECT_EQ(rec("1,0,1;2,3;4\n"), "r.csv:2: column frameRate: 0 is outside [1, 1000]");
  EXPECT_EQ(rec("1,25,2;1,3;4\n"),
            "r.csv:2: column upperLaneMarkings: lane markings must increase: '2;1'");
  EXPECT_EQ(rec("1,25,1;x,3;4\n"),
            "r.csv:2: column upperLaneMarkings: not a list of numbers separated by ';': '1;x'");
  EXPECT_EQ(rec("1,25,1,3;4\n"),
            "r.csv:2: column upperLaneMarkings: one lane marking bounds no lane");
  EXPECT_EQ(rec(""), "r.csv:1: no data row");
  EXPECT_EQ(rec("1,25,1;2,3;4\n1,25,1;2,3;4\n"),
            "r.csv:3: a recording meta file holds one data row");
  const HighDRecordingMeta m = ParseHighDRecordingMeta(rh + "3,25,1;2;3,5;6\n", "r.csv");
  EXPECT_EQ(m.upper_lane_markings.size(), 3u);
  EXPECT_EQ(m.lower_lane_markings.size(), 2u);
}

TEST(HighDTest, FilesThatDisagreeAreRefusedNamingTheFile) {
  {
    HighDFiles files;
    files.Vehicle(1, 2, 1, 10, Accelerating(60, 16, 20, 0));
    const std::string path = files.Write();
    std::ofstream(path, std::ios::app) << "3,9,0,15,4,2,20,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,1\n";
    EXPECT_EQ(ErrorOf([&] { LoadRecordings(path); }),
              path + ": vehicle 9 is not in " + (files.dir() / "07_tracksMeta.csv").string());
  }
  {
    HighDFiles files;
    files.Vehicle(1, 2, 1, 10, Accelerating(60, 16, 20, 0));
    const std::string path = files.Write();
    std::ofstream(path, std::ios::app) << "11,1,0,15,4,2,20,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,1\n";
    EXPECT_NE(ErrorOf([&] { LoadRecordings(path); }).find("frame 11 is outside its frames 1..10"),
              std::string::npos);
  }
  {
    HighDFiles files;
    files.Vehicle(1, 2, 1, 10, Accelerating(60, 16, 20, 0));
    const std::string path = files.Write(false, "7,5,4,-1,,,,60,0,0,1,1,0,2;6;10,\n");
    EXPECT_EQ(ErrorOf([&] { LoadRecordings(path); }),
              (files.dir() / "07_recordingMeta.csv").string() +
                  ": vehicle 1 drives in direction 2, which has no lane markings");
  }
  {
    HighDFiles files;
    files.Vehicle(1, 2, 1, 10, Accelerating(60, 16, 20, 0));
    const std::string path = files.Write();
    fs::remove(files.dir() / "07_tracksMeta.csv");
    EXPECT_NE(ErrorOf([&] {
                LoadRecordings(path);
              }).find((files.dir() / "07_tracksMeta.csv").string() + ": cannot open"),
              std::string::npos);
  }
  {
    HighDFiles files;
    files.Vehicle(1, 2, 1, 10, Accelerating(60, 16, 20, 0));
    const std::string path = files.Write(true);
    // A truncated gzip stream is an error, not a shorter recording.
    const auto size = fs::file_size(path);
    fs::resize_file(path, size - 12);
    EXPECT_NE(ErrorOf([&] { LoadRecordings(path); }).find(path + ": cannot read"),
              std::string::npos);
  }
  {
    HighDFiles files;
    files.Vehicle(1, 2, 1, 10, Accelerating(60, 16, 20, 0));
    const std::string path = files.Write();
    const std::string other = (files.dir() / "tracks.csv").string();
    fs::copy_file(path, other);
    EXPECT_NE(ErrorOf([&] { LoadRecordings(other); }).find("NN_tracks.csv"), std::string::npos);
  }
}

TEST(HighDTest, HeaderDetection) {
  EXPECT_TRUE(IsHighDTracksHeader(std::string(kTracksHeader).substr(0, sizeof kTracksHeader - 2)));
  EXPECT_TRUE(
      IsHighDTracksHeader("\xEF\xBB\xBF"
                          "frame,id,x,y,xVelocity,yVelocity"));
  EXPECT_FALSE(IsHighDTracksHeader("Vehicle_ID,Frame_ID,Total_Frames,Global_Time,Local_X"));
  EXPECT_FALSE(IsHighDTracksHeader("1 13 437 1118846979700 16.467 35.381"));
  EXPECT_FALSE(IsHighDTracksHeader(""));
}

// A table whose every number is on the release's 0.01 grid, as a release file reads.
HighDTable GridTable() {
  HighDTable t;
  t.meta.id = 3;
  t.meta.frame_rate = 5.0;
  t.meta.location_id = kGeneratedHighDLocationId;
  t.meta.speed_limit = -1.0;
  t.meta.duration = 0.6;
  t.meta.num_vehicles = 2;
  t.meta.num_cars = 1;
  t.meta.num_trucks = 1;
  t.meta.lower_lane_markings = {14.0, 17.83, 21.66};
  for (int id : {4, 9}) {
    HighDTrackMeta m;
    m.id = id;
    m.width = id == 4 ? 4.61 : 16.07;
    m.height = id == 4 ? 1.93 : 2.55;
    m.initial_frame = id;
    m.final_frame = id + 2;
    m.num_frames = 3;
    m.truck = id == 9;
    m.driving_direction = 2;
    t.tracks_meta.push_back(m);
    for (int f = m.initial_frame; f <= m.final_frame; ++f) {
      HighDTrackRow r;
      r.frame = f;
      r.id = id;
      r.x = (1234 + 611 * f) / 100.0;
      r.y = (1503 - 7 * f + id) / 100.0;
      r.width = m.width;
      r.height = m.height;
      r.vx = (3055 + f) / 100.0;
      r.vy = -(f % 3) / 100.0;
      r.ax = (f - 3) / 100.0;
      r.ay = -0.0;
      r.lane_id = 5;
      t.rows.push_back(r);
    }
  }
  return t;
}

TEST(HighDWriterTest, WhatIsOnTheReleaseGridReadsBackBitForBit) {
  const HighDFiles files;
  const std::string path = (files.dir() / "03_tracks.csv").string();
  const HighDTable t = GridTable();
  WriteHighD(t, path);
  const HighDTable back = ReadHighD(path);
  EXPECT_EQ(back.meta.id, 3);
  EXPECT_EQ(back.meta.frame_rate, 5.0);
  EXPECT_EQ(back.meta.location_id, kGeneratedHighDLocationId);
  EXPECT_EQ(back.meta.speed_limit, -1.0);
  EXPECT_EQ(back.meta.duration, 0.6);
  EXPECT_EQ(back.meta.num_trucks, 1);
  EXPECT_TRUE(back.meta.upper_lane_markings.empty());
  EXPECT_EQ(back.meta.lower_lane_markings, t.meta.lower_lane_markings);
  ASSERT_EQ(back.tracks_meta.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    const HighDTrackMeta &a = t.tracks_meta[i], &b = back.tracks_meta[i];
    EXPECT_EQ(std::tie(a.id, a.width, a.height, a.initial_frame, a.final_frame, a.num_frames,
                       a.truck, a.driving_direction),
              std::tie(b.id, b.width, b.height, b.initial_frame, b.final_frame, b.num_frames,
                       b.truck, b.driving_direction));
  }
  ASSERT_EQ(back.rows.size(), t.rows.size());
  for (std::size_t i = 0; i < t.rows.size(); ++i) {
    const HighDTrackRow &a = t.rows[i], &b = back.rows[i];
    EXPECT_EQ(
        std::tie(a.frame, a.id, a.x, a.y, a.width, a.height, a.vx, a.vy, a.ax, a.ay, a.lane_id),
        std::tie(b.frame, b.id, b.x, b.y, b.width, b.height, b.vx, b.vy, b.ax, b.ay, b.lane_id))
        << "row " << i;
  }
  // The generated recording is named as such, and drives in lane 1 of its one direction.
  const std::vector<Recording> recs = BuildHighDRecordings(back);
  ASSERT_EQ(recs.size(), 1u);
  EXPECT_EQ(recs[0].location, "highd-sim");
  EXPECT_EQ(recs[0].road.lanes().size(), 2u);
}

TEST(HighDWriterTest, OffGridValuesAreRoundedAndAnUnknownLocationStaysUnknown) {
  const HighDFiles files;
  const std::string path = (files.dir() / "04_tracks.csv").string();
  HighDTable t = GridTable();
  t.meta.location_id = -1;
  t.rows[0].x = 26.674999;
  t.rows[0].vy = 0.0051;
  WriteHighD(t, path);
  const HighDTable back = ReadHighD(path);
  EXPECT_EQ(back.meta.location_id, -1);
  EXPECT_EQ(back.rows[0].x, 26.67);
  EXPECT_EQ(back.rows[0].vy, 0.01);
  EXPECT_EQ(BuildHighDRecordings(back)[0].location, "highd");
}

TEST(HighDWriterTest, RefusesNamesItCouldNotReadBackAndUnwritablePlaces) {
  const HighDFiles files;
  const HighDTable t = GridTable();
  EXPECT_THROW(WriteHighD(t, (files.dir() / "03_tracks.csv.gz").string()), InputError);
  EXPECT_THROW(WriteHighD(t, (files.dir() / "tracks.txt").string()), InputError);
  try {
    WriteHighD(t, (files.dir() / "no" / "dir" / "03_tracks.csv").string());
    FAIL() << "wrote into a missing directory";
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find("03_recordingMeta.csv"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace mpdm
