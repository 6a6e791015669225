#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "mpdm/common/error.h"
#include "mpdm/common/ngsim.h"

namespace mpdm {
namespace {

using C = NgsimColumn;

// The error a parse raises; fails the test when there is none.
FileError ParseError(std::string_view text, std::string_view source = "t.csv") {
  try {
    ParseNgsim(text, source);
  } catch (const FileError& e) {
    return e;
  } catch (const std::exception& e) {
    ADD_FAILURE() << "not a FileError: " << e.what();
    return FileError(std::string(source), 0, "wrong exception");
  }
  ADD_FAILURE() << "no error for:\n" << text;
  return FileError(std::string(source), 0, "no error");
}

// Checks line and that the reason contains `words`.
#define EXPECT_FILE_ERROR(text, line_number, words)                                     \
  do {                                                                                  \
    const FileError e_ = ParseError(text);                                              \
    EXPECT_EQ(e_.line(), static_cast<std::size_t>(line_number)) << e_.what();           \
    EXPECT_NE(e_.reason().find(words), std::string::npos) << "reason: " << e_.reason(); \
  } while (0)

// Two rows of the original .txt form: blanks and tabs of varied widths, no header.
constexpr std::string_view kTxt =
    "    2   13  437 1118846980200 16.467 35.381 6451137.641 1873344.962 14.5   4.9 2  40.00  "
    "0.00  2    0    0   0.00   0.00\n"
    "\t2\t14\t437\t1118846980300\t16.447\t39.381 6451140.329 1873346.035 14.5 4.9 2 40.00 "
    "-1.25 2 0 5  12.5 9999.99  \n";

TEST(NgsimParserTest, OriginalTxtForm) {
  const NgsimTable t = ParseNgsim(kTxt, "trajectories-0750am-0805am.txt");
  EXPECT_EQ(t.source, "trajectories-0750am-0805am.txt");
  ASSERT_EQ(t.rows.size(), 2u);
  const NgsimRow& a = t.rows[0];
  EXPECT_EQ(a.vehicle_id, 2);
  EXPECT_EQ(a.frame_id, 13);
  EXPECT_EQ(a.total_frames, 437);
  EXPECT_EQ(a.global_time_ms, 1118846980200);
  EXPECT_EQ(a.local_x, 16.467);
  EXPECT_EQ(a.local_y, 35.381);
  EXPECT_EQ(a.global_x, 6451137.641);
  EXPECT_EQ(a.global_y, 1873344.962);
  EXPECT_EQ(a.length, 14.5);
  EXPECT_EQ(a.width, 4.9);
  EXPECT_EQ(a.vehicle_class, 2);
  EXPECT_EQ(a.velocity, 40.0);
  EXPECT_EQ(a.acceleration, 0.0);
  EXPECT_EQ(a.lane_id, 2);
  EXPECT_EQ(a.preceding, 0);
  EXPECT_EQ(a.following, 0);
  const NgsimRow& b = t.rows[1];
  EXPECT_EQ(b.frame_id, 14);
  EXPECT_EQ(b.local_y, 39.381);
  EXPECT_EQ(b.acceleration, -1.25);
  EXPECT_EQ(b.following, 5);
  EXPECT_EQ(b.space_headway, 12.5);
  EXPECT_EQ(b.time_headway, 9999.99);
  for (int c = 0; c < kNgsimColumnCount; ++c) {
    EXPECT_EQ(t.present[c], c < kNgsimCoreColumnCount) << NgsimColumnName(NgsimColumn(c));
  }
  // No Location column: one location, the default.
  ASSERT_EQ(t.locations.size(), 1u);
  EXPECT_EQ(t.locations[0], "");
  EXPECT_EQ(b.location, 0);
  EXPECT_EQ(b.o_zone, 0);
}

TEST(NgsimParserTest, HeaderlessCommaSeparated) {
  const NgsimTable t =
      ParseNgsim("7,100,20,1113433135300,5.5,100.25,1,2,15,6,3,30.5,1.5,4,6,8,50,1.64\n", "x.csv");
  ASSERT_EQ(t.rows.size(), 1u);
  const NgsimRow& r = t.rows[0];
  EXPECT_EQ(r.vehicle_id, 7);
  EXPECT_EQ(r.frame_id, 100);
  EXPECT_EQ(r.vehicle_class, 3);
  EXPECT_EQ(r.velocity, 30.5);
  EXPECT_EQ(r.lane_id, 4);
  EXPECT_EQ(r.preceding, 6);
  EXPECT_EQ(r.following, 8);
  EXPECT_EQ(r.time_headway, 1.64);
  EXPECT_TRUE(t.Has(C::kTimeHeadway));
  EXPECT_FALSE(t.Has(C::kLocation));
}

// The portal's column order (zones between Lane_ID and Preceding), "v_length" in lower case,
// empty and NA optional fields, two sites.
constexpr std::string_view kPortal =
    "Vehicle_ID,Frame_ID,Total_Frames,Global_Time,Local_X,Local_Y,Global_X,Global_Y,v_length,"
    "v_Width,v_Class,v_Vel,v_Acc,Lane_ID,O_Zone,D_Zone,Int_ID,Section_ID,Direction,Movement,"
    "Preceding,Following,Space_Headway,Time_Headway,Location\n"
    "515,2330,1123,1118848075000,30.034,188.062,6451203.729,1873252.549,13.5,6.4,2,37.52,"
    "11.2,3,,,,,,,500,523,85.1,2.27,us-101\n"
    "515,2331,1123,1118848075100,30.1,191.9,6451204.0,1873255.0,13.5,6.4,2,38.6,11.2,3,"
    "NA,NA,NA,NA,NA,NA,500,523,85.0,2.2,us-101\n"
    "1,15,505,1163019100100,59.3,32.6,2230520.1,1375611.8,14.8,7.4,2,0,0,1,101,213,0,1,2,1,0,"
    "8,0,0,lankershim\n"
    "515,2330,1123,1118848075000,1,2,3,4,5,6,2,7,8,3,NA,NA,NA,NA,NA,NA,0,0,0,0,i-80\n";

TEST(NgsimParserTest, PortalCsvWithSeveralLocations) {
  const NgsimTable t = ParseNgsim(kPortal, "portal.csv");
  ASSERT_EQ(t.rows.size(), 4u);
  for (int c = 0; c < kNgsimColumnCount; ++c) EXPECT_TRUE(t.present[c]);
  ASSERT_EQ(t.locations.size(), 3u);  // in order of appearance
  EXPECT_EQ(t.locations[t.rows[0].location], "us-101");
  EXPECT_EQ(t.rows[1].location, t.rows[0].location);
  EXPECT_EQ(t.locations[t.rows[2].location], "lankershim");
  EXPECT_EQ(t.locations[t.rows[3].location], "i-80");

  const NgsimRow& a = t.rows[0];
  EXPECT_EQ(a.vehicle_id, 515);
  EXPECT_EQ(a.frame_id, 2330);
  EXPECT_EQ(a.global_x, 6451203.729);
  EXPECT_EQ(a.length, 13.5);
  EXPECT_EQ(a.width, 6.4);
  EXPECT_EQ(a.acceleration, 11.2);
  EXPECT_EQ(a.lane_id, 3);
  EXPECT_EQ(a.o_zone, 0);
  EXPECT_EQ(a.movement, 0);
  EXPECT_EQ(a.preceding, 500);
  EXPECT_EQ(a.following, 523);
  EXPECT_EQ(a.space_headway, 85.1);
  EXPECT_EQ(a.time_headway, 2.27);
  const NgsimRow& l = t.rows[2];
  EXPECT_EQ(l.o_zone, 101);
  EXPECT_EQ(l.d_zone, 213);
  EXPECT_EQ(l.int_id, 0);
  EXPECT_EQ(l.section_id, 1);
  EXPECT_EQ(l.direction, 2);
  EXPECT_EQ(l.movement, 1);
  EXPECT_EQ(l.following, 8);
  // Vehicle 515 frame 2330 at i-80 is not a duplicate of the same key at us-101.
  EXPECT_EQ(t.rows[3].local_x, 1.0);
}

TEST(NgsimParserTest, SubsetCsvDefaultsAndPresentFlags) {
  const NgsimTable t = ParseNgsim(
      "Vehicle_ID,Frame_ID,Total_Frames,Global_Time,Local_X,Local_Y,v_Vel,v_Acc,Space_Headway,"
      "Time_Headway,Location\n"
      "31,63,465,1118846985200,53.509,38.625,35.687,0.000,60.021,1.68,us-101\n",
      "subset.csv");
  ASSERT_EQ(t.rows.size(), 1u);
  const NgsimRow& r = t.rows[0];
  EXPECT_EQ(r.vehicle_id, 31);
  EXPECT_EQ(r.total_frames, 465);
  EXPECT_EQ(r.local_x, 53.509);
  EXPECT_EQ(r.velocity, 35.687);
  EXPECT_EQ(r.space_headway, 60.021);
  EXPECT_EQ(r.time_headway, 1.68);
  // Absent columns: flags false, NgsimRow's defaults.
  for (C c : {C::kGlobalX, C::kGlobalY, C::kLength, C::kWidth, C::kClass, C::kLaneId, C::kPreceding,
              C::kFollowing, C::kOZone, C::kMovement}) {
    EXPECT_FALSE(t.Has(c)) << NgsimColumnName(c);
  }
  for (C c : {C::kVehicleId, C::kFrameId, C::kTotalFrames, C::kGlobalTime, C::kLocalX, C::kLocalY,
              C::kVelocity, C::kAcceleration, C::kSpaceHeadway, C::kTimeHeadway, C::kLocation}) {
    EXPECT_TRUE(t.Has(c)) << NgsimColumnName(c);
  }
  EXPECT_EQ(r.vehicle_class, 2);
  EXPECT_EQ(r.lane_id, 0);
  EXPECT_EQ(r.length, 0.0);
  EXPECT_EQ(r.global_x, 0.0);
  EXPECT_EQ(r.preceding, 0);
  EXPECT_EQ(t.locations[r.location], "us-101");
}

TEST(NgsimParserTest, MinimalColumnsWithDefaultLocation) {
  NgsimReadOptions options;
  options.default_location = "i-80";
  const NgsimTable t =
      ParseNgsim("Local_Y,Local_X,Frame_ID,Vehicle_ID\n1.5,2.5,3,4\n", "m.csv", options);
  ASSERT_EQ(t.rows.size(), 1u);
  EXPECT_EQ(t.rows[0].local_y, 1.5);
  EXPECT_EQ(t.rows[0].local_x, 2.5);
  EXPECT_EQ(t.rows[0].frame_id, 3);
  EXPECT_EQ(t.rows[0].vehicle_id, 4);
  EXPECT_EQ(t.rows[0].global_time_ms, 0);
  EXPECT_FALSE(t.Has(C::kLocation));
  ASSERT_EQ(t.locations.size(), 1u);
  EXPECT_EQ(t.locations[t.rows[0].location], "i-80");
}

TEST(NgsimParserTest, EmptyOrNaLocationTakesTheDefault) {
  NgsimReadOptions options;
  options.default_location = "us-101";
  const NgsimTable t = ParseNgsim(
      "Vehicle_ID,Frame_ID,Local_X,Local_Y,Location\n1,1,0,0,\n1,2,0,0,NA\n1,3,0,0,i-80\n", "l",
      options);
  ASSERT_EQ(t.rows.size(), 3u);
  EXPECT_EQ(t.locations[t.rows[0].location], "us-101");
  EXPECT_EQ(t.locations[t.rows[1].location], "us-101");
  EXPECT_EQ(t.locations[t.rows[2].location], "i-80");
}

TEST(NgsimParserTest, HeaderNamesAreCaseInsensitiveWithVariants) {
  const NgsimTable t = ParseNgsim(
      "VEHICLE_ID, frame_id ,\"Local_X\",local y,Global-Time,V_VEL,Space_Hdwy,Time_Hdwy,"
      "Preceeding,lane\n"
      "9,10,1.25,2.5,1000,3.75,40,1.5,8,2\n",
      "v.csv");
  ASSERT_EQ(t.rows.size(), 1u);
  const NgsimRow& r = t.rows[0];
  EXPECT_EQ(r.vehicle_id, 9);
  EXPECT_EQ(r.frame_id, 10);
  EXPECT_EQ(r.local_x, 1.25);
  EXPECT_EQ(r.local_y, 2.5);
  EXPECT_EQ(r.global_time_ms, 1000);
  EXPECT_EQ(r.velocity, 3.75);
  EXPECT_EQ(r.space_headway, 40.0);
  EXPECT_EQ(r.time_headway, 1.5);
  EXPECT_EQ(r.preceding, 8);
  EXPECT_EQ(r.lane_id, 2);
}

TEST(NgsimParserTest, CrlfBomBlankLinesAndNoFinalNewline) {
  const std::string text =
      "\xEF\xBB\xBF"
      "Vehicle_ID,Frame_ID,Local_X,Local_Y,Location\r\n"
      "\r\n"
      "1,2,3.5,4.25,us-101\r\n"
      "   \r\n"
      "1,3,3.75,8.5,us-101";
  const NgsimTable t = ParseNgsim(text, "crlf.csv");
  ASSERT_EQ(t.rows.size(), 2u);
  EXPECT_EQ(t.rows[0].local_x, 3.5);
  EXPECT_EQ(t.rows[1].frame_id, 3);
  EXPECT_EQ(t.rows[1].local_y, 8.5);
  ASSERT_EQ(t.locations.size(), 1u);
  EXPECT_EQ(t.locations[t.rows[0].location], "us-101");  // no '\r' kept
}

TEST(NgsimParserTest, TxtWithCrlfAndLeadingBlankLines) {
  const NgsimTable t = ParseNgsim("\n\r\n1 2 3 4 5 6 7 8 9 10 2 12 13 1 0 0 17 18\r\n", "crlf.txt");
  ASSERT_EQ(t.rows.size(), 1u);
  EXPECT_EQ(t.rows[0].time_headway, 18.0);
  EXPECT_EQ(t.rows[0].vehicle_class, 2);
}

TEST(NgsimParserTest, IntegralValuesInIntegerColumnsAreAccepted) {
  const NgsimTable t =
      ParseNgsim("Vehicle_ID,Frame_ID,Local_X,Local_Y,v_Class\n12.0,+7,1,-2.5,3.000\n", "i");
  ASSERT_EQ(t.rows.size(), 1u);
  EXPECT_EQ(t.rows[0].vehicle_id, 12);
  EXPECT_EQ(t.rows[0].frame_id, 7);
  EXPECT_EQ(t.rows[0].local_y, -2.5);
  EXPECT_EQ(t.rows[0].vehicle_class, 3);
}

// Padding, quotes, "12.0" integers and NA take a slower path than plain lines; both must read
// the same values.
TEST(NgsimParserTest, IrregularLinesReadLikeRegularOnes) {
  const NgsimTable t = ParseNgsim(
      "Vehicle_ID,Frame_ID,Local_X,Local_Y,O_Zone,Location\n"
      "1,1,2.5,3.5,7,us-101\n"
      " 1 , 2 ,\t2.5 , 3.5 , 7 , us-101 \n"
      "\"1\",3,\"2.5\",3.5,7,\"us-101\"\n"
      "1.0,4,2.5,3.5,7.0,us-101\n"
      "1,5,2.5,3.5,,us-101\n"
      "1,6,2.5,3.5,NA,northbound\n"
      "1,7,2.5,3.5,na,NaN\n"
      "1,8,+2.5,3.5e0,7,us-101\r\n",
      "irregular.csv");
  ASSERT_EQ(t.rows.size(), 8u);
  for (std::size_t i = 0; i < t.rows.size(); ++i) {
    SCOPED_TRACE("row " + std::to_string(i));
    const NgsimRow& r = t.rows[i];
    EXPECT_EQ(r.vehicle_id, 1);
    EXPECT_EQ(r.frame_id, static_cast<std::int64_t>(i + 1));
    EXPECT_EQ(r.local_x, 2.5);
    EXPECT_EQ(r.local_y, 3.5);
    EXPECT_EQ(r.o_zone, (i == 4 || i == 5 || i == 6) ? 0 : 7);
  }
  ASSERT_EQ(t.locations.size(), 3u);
  EXPECT_EQ(t.locations[0], "us-101");
  EXPECT_EQ(t.locations[t.rows[5].location], "northbound");
  EXPECT_EQ(t.locations[t.rows[6].location], "");  // NaN: missing, the (empty) default
  for (int i : {0, 1, 2, 3, 4, 7}) EXPECT_EQ(t.rows[i].location, 0);
}

TEST(NgsimParserTest, WhitespaceSeparatedWithHeader) {
  const NgsimTable t = ParseNgsim(
      "Vehicle_ID\tFrame_ID  Local_X Local_Y Location\n"
      "  4\t5  1.5 2.5 \"i-80\"\n"
      "4 6 1.5 2.5 i-80\n",
      "ws.txt");
  ASSERT_EQ(t.rows.size(), 2u);
  EXPECT_EQ(t.rows[1].frame_id, 6);
  EXPECT_EQ(t.rows[0].local_y, 2.5);
  ASSERT_EQ(t.locations.size(), 1u);
  EXPECT_EQ(t.locations[0], "i-80");
}

TEST(NgsimParserTest, HeaderOnlyGivesNoRows) {
  const NgsimTable t = ParseNgsim("Vehicle_ID,Frame_ID,Local_X,Local_Y\n", "h");
  EXPECT_TRUE(t.rows.empty());
  EXPECT_TRUE(t.Has(C::kLocalY));
}

TEST(NgsimParserTest, ColumnNames) {
  EXPECT_EQ(NgsimColumnName(C::kVehicleId), "Vehicle_ID");
  EXPECT_EQ(NgsimColumnName(C::kLength), "v_Length");
  EXPECT_EQ(NgsimColumnName(C::kVelocity), "v_Vel");
  EXPECT_EQ(NgsimColumnName(C::kTimeHeadway), "Time_Headway");
  EXPECT_EQ(NgsimColumnName(C::kOZone), "O_Zone");
  EXPECT_EQ(NgsimColumnName(C::kLocation), "Location");
  EXPECT_THROW(NgsimColumnName(C::kCount), std::invalid_argument);
}

// ---- Bad input ----------------------------------------------------------------------------

constexpr std::string_view kSubsetHeader = "Vehicle_ID,Frame_ID,Local_X,Local_Y,v_Vel,Location\n";

std::string Subset(std::string_view rows) { return std::string(kSubsetHeader) + std::string(rows); }

TEST(NgsimParserErrorTest, EmptyFile) {
  EXPECT_FILE_ERROR("", 0, "empty file");
  EXPECT_FILE_ERROR("\n\r\n  \t\n", 0, "empty file");
  EXPECT_FILE_ERROR("\xEF\xBB\xBF", 0, "empty file");
  EXPECT_EQ(std::string(ParseError("", "a.csv").what()), "a.csv: empty file");
}

TEST(NgsimParserErrorTest, NotNgsim) {
  EXPECT_FILE_ERROR("Lorem ipsum dolor sit amet.\nSecond line.\n", 1,
                    "not an NGSIM trajectory table");
  EXPECT_FILE_ERROR("veh_id,target_vel_x,target_vel_y\n1,0.5,12.0\n", 1,
                    "not an NGSIM trajectory table");
  EXPECT_FILE_ERROR(std::string("\x7f\x45\x4c\x46\x02\x01\x01\0\0\0\0", 11), 1,
                    "not an NGSIM trajectory table");
  EXPECT_FILE_ERROR(std::string("\x01\x02\x03\xff\xfe\n\0\0", 8), 1,
                    "not an NGSIM trajectory table");
  EXPECT_FILE_ERROR("1,2,3\n4,5,6\n", 1,
                    "not an NGSIM trajectory table: expected 18 fields, "
                    "found 3");
  // The reason quotes the offending field with unprintable bytes escaped.
  EXPECT_FILE_ERROR("\x01zz,q\n", 1, "'\\x01zz'");
}

TEST(NgsimParserErrorTest, UnknownColumnIsNamedAtItsLine) {
  EXPECT_FILE_ERROR("Vehicle_ID,Frame_ID,Local_X,Local_Y,Colour\n1,2,3,4,red\n", 1,
                    "unknown column 'Colour'");
  // Blank lines before the header count.
  EXPECT_FILE_ERROR("\n\nVehicle_ID,Frame_ID,Local_X,Local_Y,Speed_mph\n", 3,
                    "unknown column 'Speed_mph'");
}

TEST(NgsimParserErrorTest, MissingOrDuplicateColumn) {
  EXPECT_FILE_ERROR("Vehicle_ID,Frame_ID,Local_X,Location\n1,2,3,us-101\n", 1,
                    "missing required column Local_Y");
  EXPECT_FILE_ERROR("Vehicle_ID,Frame_ID,Local_X,Local_Y,v_Vel,velocity\n", 1,
                    "duplicate column 'velocity'");
}

TEST(NgsimParserErrorTest, TruncatedAndOverlongLines) {
  EXPECT_FILE_ERROR(Subset("1,1,2.0,3.0,4.0,us-101\n1,2,2.0,3.0\n"), 3,
                    "expected 6 fields, found 4");
  EXPECT_FILE_ERROR(Subset("1,1,2.0,3.0,4.0,us-101,extra\n"), 2, "expected 6 fields, found 7");
  EXPECT_FILE_ERROR(Subset("1,1,2.0,3.0,4.0,us-101,\n"), 2, "expected 6 fields, found 7");
  // A file cut in the middle of its last line.
  EXPECT_FILE_ERROR(Subset("1,1,2.0,3.0,4.0,us-101\n1,2,2."), 3, "expected 6 fields, found 3");
  EXPECT_FILE_ERROR(std::string(kTxt) + "2 15 437 1118846980400 16.4\n", 3,
                    "expected 18 fields, found 5");
  EXPECT_FILE_ERROR(std::string(kTxt) + "2 15 437 1 1 1 1 1 1 1 1 1 1 1 1 1 1 1 1\n", 3,
                    "expected 18 fields, found 19");
}

TEST(NgsimParserErrorTest, NonNumericField) {
  EXPECT_FILE_ERROR(Subset("1,1,abc,3.0,4.0,us-101\n"), 2, "column Local_X: 'abc' is not a number");
  EXPECT_FILE_ERROR(Subset("1,1,2.0,3.0,4.0,us-101\n1,2,1.5x,3.0,4.0,us-101\n"), 3,
                    "column Local_X: '1.5x' is not a number");
  EXPECT_FILE_ERROR(Subset("1,1,2.0,,4.0,us-101\n"), 2, "column Local_Y: empty field");
  EXPECT_FILE_ERROR(Subset("x1,1,2.0,3.0,4.0,us-101\n"), 2,
                    "column Vehicle_ID: 'x1' is not a number");
  EXPECT_FILE_ERROR(Subset("1,1,2.0,3.0,NA,us-101\n"), 2, "column v_Vel: 'NA' is not a number");
  EXPECT_FILE_ERROR(Subset("1,1,2.0,3.0,0x10,us-101\n"), 2, "column v_Vel: '0x10' is not a number");
  // Optional portal columns accept NA, but not text.
  EXPECT_FILE_ERROR("Vehicle_ID,Frame_ID,Local_X,Local_Y,O_Zone\n1,2,3,4,north\n", 2,
                    "column O_Zone: 'north' is not a number");
}

TEST(NgsimParserErrorTest, NonFiniteValue) {
  EXPECT_FILE_ERROR(Subset("1,1,2.0,3.0,nan,us-101\n"), 2, "column v_Vel: non-finite value");
  EXPECT_FILE_ERROR(Subset("1,1,2.0,3.0,inf,us-101\n"), 2, "column v_Vel: non-finite value");
  EXPECT_FILE_ERROR(Subset("1,1,-Infinity,3.0,1,us-101\n"), 2, "column Local_X: non-finite value");
  EXPECT_FILE_ERROR(Subset("1,1,1e999,3.0,1,us-101\n"), 2,
                    "column Local_X: '1e999' is out of range");
  // A .txt whose first line holds nan is still data, not a header.
  EXPECT_FILE_ERROR("1 2 3 4 nan 6 7 8 9 10 2 12 13 1 0 0 17 18\n", 1,
                    "column Local_X: non-finite value");
}

TEST(NgsimParserErrorTest, FractionalOrOutOfRangeInteger) {
  EXPECT_FILE_ERROR(Subset("3.5,1,2.0,3.0,4.0,us-101\n"), 2, "Vehicle_ID: '3.5' is not an integer");
  EXPECT_FILE_ERROR(Subset("3,1e-1,2.0,3.0,4.0,us-101\n"), 2, "Frame_ID: '1e-1' is not an integer");
  EXPECT_FILE_ERROR("Vehicle_ID,Frame_ID,Local_X,Local_Y,Lane_ID\n1,2,3,4,99999999999\n", 2,
                    "column Lane_ID: '99999999999' is out of range");
  EXPECT_FILE_ERROR(Subset("99999999999999999999,1,2.0,3.0,4.0,us-101\n"), 2,
                    "column Vehicle_ID: '99999999999999999999' is out of range");
}

TEST(NgsimParserErrorTest, DuplicateVehicleFrame) {
  // Sorted by vehicle, then frame: the duplicate breaks the order.
  EXPECT_FILE_ERROR(Subset("12,344,1,1,1,us-101\n12,345,1,1,1,us-101\n12,345,2,2,2,us-101\n"), 4,
                    "duplicate row for vehicle 12 frame 345 (first at line 3)");
  // Unsorted rows, a blank line in between, and two duplicate pairs: the earlier second
  // occurrence is reported.
  const std::string unsorted = Subset(
      "5,9,1,1,1,us-101\n"     // line 2
      "12,345,1,1,1,us-101\n"  // line 3
      "1,1,1,1,1,us-101\n"     // line 4
      "\n"                     // line 5
      "5,9,1,1,1,i-80\n"       // line 6: other location, not a duplicate
      "12,345,1,1,1,us-101\n"  // line 7
      "5,9,1,1,1,us-101\n");   // line 8
  EXPECT_FILE_ERROR(unsorted, 7, "duplicate row for vehicle 12 frame 345 (first at line 3)");
  // IDs spread too widely to pack into one 64-bit key take the general path.
  EXPECT_FILE_ERROR(Subset("-9000000000000000000,1,1,1,1,a\n9000000000000000000,7,1,1,1,a\n"
                           "-9000000000000000000,1,1,1,1,a\n"),
                    4, "duplicate row for vehicle -9000000000000000000 frame 1 (first at line 2)");
}

TEST(NgsimParserErrorTest, NoDuplicateAcrossLocationsOrWideIds) {
  EXPECT_NO_THROW(ParseNgsim(Subset("3,1,1,1,1,a\n3,1,1,1,1,b\n2,1,1,1,1,a\n"), "ok"));
  EXPECT_NO_THROW(
      ParseNgsim(Subset("-9000000000000000000,1,1,1,1,a\n9000000000000000000,1,1,1,1,a\n"
                        "-9000000000000000000,2,1,1,1,a\n"),
                 "ok"));
}

// ---- Writer ---------------------------------------------------------------------------------

NgsimTable SampleTable() {
  NgsimTable t;
  t.source = "sample";
  t.locations = {"us-101", "lankershim"};
  t.present.fill(true);
  NgsimRow a;
  a.vehicle_id = 2;
  a.frame_id = 13;
  a.total_frames = 437;
  a.global_time_ms = 1118846980200;
  a.local_x = 16.467;
  a.local_y = 35.381;
  a.global_x = 6451137.641;
  a.global_y = 1873344.962;
  a.length = 14.5;
  a.width = 4.9;
  a.vehicle_class = 2;
  a.velocity = 40.0;
  a.acceleration = -0.003;
  a.lane_id = 2;
  a.preceding = 0;
  a.following = 7;
  a.space_headway = 0.0;
  a.time_headway = 9999.99;
  a.location = 0;
  NgsimRow b = a;
  b.vehicle_id = 1234567;
  b.frame_id = 14;
  b.local_x = -0.5;
  b.local_y = 1.0 / 3.0;  // not on the 3-decimal grid: written in its shortest exact form
  b.velocity = 1e-7;
  b.o_zone = 101;
  b.d_zone = 213;
  b.int_id = 1;
  b.section_id = 2;
  b.direction = 4;
  b.movement = 3;
  b.location = 1;
  t.rows = {a, b};
  return t;
}

void ExpectSameRows(const NgsimTable& a, const NgsimTable& b) {
  ASSERT_EQ(a.rows.size(), b.rows.size());
  for (std::size_t i = 0; i < a.rows.size(); ++i) {
    const NgsimRow& x = a.rows[i];
    const NgsimRow& y = b.rows[i];
    SCOPED_TRACE("row " + std::to_string(i));
    EXPECT_EQ(x.vehicle_id, y.vehicle_id);
    EXPECT_EQ(x.frame_id, y.frame_id);
    EXPECT_EQ(x.total_frames, y.total_frames);
    EXPECT_EQ(x.global_time_ms, y.global_time_ms);
    EXPECT_EQ(x.local_x, y.local_x);
    EXPECT_EQ(x.local_y, y.local_y);
    EXPECT_EQ(x.global_x, y.global_x);
    EXPECT_EQ(x.global_y, y.global_y);
    EXPECT_EQ(x.length, y.length);
    EXPECT_EQ(x.width, y.width);
    EXPECT_EQ(x.vehicle_class, y.vehicle_class);
    EXPECT_EQ(x.velocity, y.velocity);
    EXPECT_EQ(x.acceleration, y.acceleration);
    EXPECT_EQ(x.lane_id, y.lane_id);
    EXPECT_EQ(x.preceding, y.preceding);
    EXPECT_EQ(x.following, y.following);
    EXPECT_EQ(x.space_headway, y.space_headway);
    EXPECT_EQ(x.time_headway, y.time_headway);
    EXPECT_EQ(x.o_zone, y.o_zone);
    EXPECT_EQ(x.d_zone, y.d_zone);
    EXPECT_EQ(x.int_id, y.int_id);
    EXPECT_EQ(x.section_id, y.section_id);
    EXPECT_EQ(x.direction, y.direction);
    EXPECT_EQ(x.movement, y.movement);
    EXPECT_EQ(a.locations.at(x.location), b.locations.at(y.location));
  }
}

TEST(NgsimWriterTest, WritesThePortalFormWithThreeDecimals) {
  std::ostringstream out;
  WriteNgsimCsv(SampleTable(), out);
  const std::string text = out.str();
  const std::string header =
      "Vehicle_ID,Frame_ID,Total_Frames,Global_Time,Local_X,Local_Y,Global_X,Global_Y,v_Length,"
      "v_Width,v_Class,v_Vel,v_Acc,Lane_ID,Preceding,Following,Space_Headway,Time_Headway,"
      "O_Zone,D_Zone,Int_ID,Section_ID,Direction,Movement,Location\n";
  const std::string row1 =
      "2,13,437,1118846980200,16.467,35.381,6451137.641,1873344.962,14.500,4.900,2,40.000,"
      "-0.003,2,0,7,0.000,9999.990,0,0,0,0,0,0,us-101\n";
  const std::string row2 =
      "1234567,14,437,1118846980200,-0.500,0.3333333333333333,6451137.641,1873344.962,14.500,"
      "4.900,2,1e-07,-0.003,2,0,7,0.000,9999.990,101,213,1,2,4,3,lankershim\n";
  EXPECT_EQ(text, header + row1 + row2);
}

// The 3-decimal fields are exactly std::to_chars(v, fixed, 3) of the value.
TEST(NgsimWriterTest, ThreeDecimalsMatchToChars) {
  NgsimTable t;
  t.locations = {"x"};
  std::uint64_t state = 12345;
  std::vector<double> values;
  for (int i = 0; i < 3000; ++i) {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    const auto k = static_cast<std::int64_t>(state >> 24) % 20000000000LL - 10000000000LL;
    values.push_back(static_cast<double>(k >> (i % 20)) / 1000.0);
  }
  for (double v : {0.0, -0.0, 0.001, -0.001, 0.5, 999.999, -1000.0, 8999999999.999}) {
    values.push_back(v);
  }
  for (std::size_t i = 0; i < values.size(); ++i) {
    NgsimRow r;
    r.frame_id = static_cast<std::int64_t>(i);
    r.local_x = values[i];
    t.rows.push_back(r);
  }
  std::ostringstream out;
  WriteNgsimCsv(t, out);
  std::istringstream in(out.str());
  std::string line;
  std::getline(in, line);  // header
  for (double v : values) {
    ASSERT_TRUE(std::getline(in, line));
    std::size_t begin = 0;
    for (int comma = 0; comma < 4; ++comma) begin = line.find(',', begin) + 1;
    const std::string field = line.substr(begin, line.find(',', begin) - begin);
    char expected[64];
    const auto r =
        std::to_chars(expected, expected + sizeof expected, v, std::chars_format::fixed, 3);
    EXPECT_EQ(field, std::string(expected, r.ptr)) << v;
  }
  const NgsimTable back = ParseNgsim(out.str(), "sweep");
  ExpectSameRows(t, back);
}

TEST(NgsimWriterTest, RoundTripIsExact) {
  const NgsimTable t = SampleTable();
  std::ostringstream out;
  WriteNgsimCsv(t, out);
  const NgsimTable back = ParseNgsim(out.str(), "roundtrip");
  ExpectSameRows(t, back);
  for (int c = 0; c < kNgsimColumnCount; ++c) EXPECT_TRUE(back.present[c]);
}

TEST(NgsimWriterTest, RoundTripOfParsedPortalCsv) {
  const NgsimTable t = ParseNgsim(kPortal, "portal.csv");
  std::ostringstream out;
  WriteNgsimCsv(t, out);
  ExpectSameRows(t, ParseNgsim(out.str(), "again"));
}

TEST(NgsimWriterTest, RejectsTablesItCouldNotReadBack) {
  NgsimTable t = SampleTable();
  t.rows[0].velocity = std::nan("");
  std::ostringstream out;
  EXPECT_THROW(WriteNgsimCsv(t, out), std::invalid_argument);
  t = SampleTable();
  t.rows[1].location = 2;
  EXPECT_THROW(WriteNgsimCsv(t, out), std::invalid_argument);
  t = SampleTable();
  t.locations[1] = "a,b";
  EXPECT_THROW(WriteNgsimCsv(t, out), std::invalid_argument);
  EXPECT_TRUE(out.str().empty());
}

class NgsimFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    char pattern[] = "/tmp/ngsim_test_XXXXXX";
    ASSERT_NE(mkdtemp(pattern), nullptr);
    dir_ = pattern;
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::filesystem::path dir_;
};

TEST_F(NgsimFileTest, WriteThenReadFile) {
  const std::string path = (dir_ / "t.csv").string();
  const NgsimTable t = SampleTable();
  WriteNgsimCsvFile(t, path);
  const NgsimTable back = ReadNgsimFile(path);
  EXPECT_EQ(back.source, path);
  ExpectSameRows(t, back);
}

TEST_F(NgsimFileTest, ErrorsNameTheFile) {
  const std::string missing = (dir_ / "missing.csv").string();
  try {
    ReadNgsimFile(missing);
    ADD_FAILURE() << "no error";
  } catch (const FileError& e) {
    EXPECT_EQ(e.file(), missing);
    EXPECT_EQ(e.line(), 0u);
    EXPECT_EQ(e.reason(), "cannot open: No such file or directory");
  }
  EXPECT_THROW(ReadNgsimFile(dir_.string()), FileError);
  EXPECT_THROW(WriteNgsimCsvFile(SampleTable(), (dir_ / "no" / "dir.csv").string()), FileError);
  if (access("/dev/full", W_OK) == 0) {  // every write fails with ENOSPC
    try {
      WriteNgsimCsvFile(SampleTable(), "/dev/full");
      ADD_FAILURE() << "no error";
    } catch (const FileError& e) {
      EXPECT_EQ(e.reason(), "cannot write: No space left on device");
    }
  }

  const std::string bad = (dir_ / "bad.csv").string();
  std::ofstream(bad) << "Vehicle_ID,Frame_ID,Local_X,Local_Y\n1,2,3,4\n1,2,x,4\n";
  try {
    ReadNgsimFile(bad);
    ADD_FAILURE() << "no error";
  } catch (const FileError& e) {
    EXPECT_EQ(std::string(e.what()), bad + ":3: column Local_X: 'x' is not a number");
  }
  const std::string empty = (dir_ / "empty.csv").string();
  std::ofstream(empty).close();
  EXPECT_THROW(ReadNgsimFile(empty), FileError);
}

// A pipe cannot be mapped: the read() fallback.
TEST_F(NgsimFileTest, ReadsFromAFifo) {
  const std::string path = (dir_ / "fifo").string();
  ASSERT_EQ(mkfifo(path.c_str(), 0600), 0);
  std::thread writer([&path] {
    std::ofstream out(path);
    out << "Vehicle_ID,Frame_ID,Local_X,Local_Y\n";
    for (int i = 0; i < 20000; ++i) out << "1," << i << ",1.5,2.5\n";
  });
  const NgsimTable t = ReadNgsimFile(path);
  writer.join();
  ASSERT_EQ(t.rows.size(), 20000u);
  EXPECT_EQ(t.rows[19999].frame_id, 19999);
  EXPECT_EQ(t.rows[19999].local_y, 2.5);
}

}  // namespace
}  // namespace mpdm
