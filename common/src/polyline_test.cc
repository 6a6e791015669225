#include "mpdm/common/polyline.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace mpdm {
namespace {

using Eigen::Vector2d;
constexpr double kPi = std::numbers::pi;

template <typename F>
std::string InvalidArgumentMessage(F&& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

// Chords of a circle of radius `radius` about the origin, starting at (0, -radius) heading +x and
// turning left (counter-clockwise) through `sweep` rad in `segments` equal steps. The centre is
// therefore on the left: a point at radius r has d = radius - r.
Polyline SampledCircle(double radius, double sweep, int segments) {
  std::vector<Vector2d> points;
  for (int k = 0; k <= segments; ++k) {
    const double angle = sweep * k / segments;
    points.emplace_back(radius * std::sin(angle), -radius * std::cos(angle));
  }
  return Polyline(std::move(points));
}

// Out along +x, round a half circle of radius 5 and back along -x 10 m above: the two arms are
// close in space and far apart in s.
Polyline Hairpin() {
  std::vector<Vector2d> points;
  for (int i = 0; i <= 50; ++i) points.emplace_back(2.0 * i, 0.0);
  for (int k = 1; k < 20; ++k) {
    const double angle = kPi * k / 20;
    points.emplace_back(100.0 + 5.0 * std::sin(angle), 5.0 - 5.0 * std::cos(angle));
  }
  for (int i = 50; i >= 0; --i) points.emplace_back(2.0 * i, 10.0);
  return Polyline(std::move(points));
}

// Distance from p to the polyline with its end segments extended, by brute force.
double DistanceToPolyline(const Polyline& line, const Vector2d& p) {
  const auto& pts = line.points();
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i + 1 < pts.size(); ++i) {
    const Vector2d ab = pts[i + 1] - pts[i];
    double t = (p - pts[i]).dot(ab) / ab.squaredNorm();
    if (i > 0) t = std::max(t, 0.0);
    if (i + 2 < pts.size()) t = std::min(t, 1.0);
    best = std::min(best, (p - (pts[i] + t * ab)).norm());
  }
  return best;
}

TEST(PolylineTest, PreconditionsNameThePoints) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::string message = InvalidArgumentMessage([] { Polyline({Vector2d(0, 0)}); });
  EXPECT_EQ(message.rfind("points: ", 0), 0u) << message;
  EXPECT_NE(message.find("at least two"), std::string::npos) << message;

  message = InvalidArgumentMessage([nan] { Polyline({Vector2d(0, 0), Vector2d(1, nan)}); });
  EXPECT_EQ(message.rfind("points: ", 0), 0u) << message;
  EXPECT_NE(message.find("point 1"), std::string::npos) << message;
  EXPECT_NE(message.find("not finite"), std::string::npos) << message;

  message = InvalidArgumentMessage([] {
    Polyline({Vector2d(0, 0), Vector2d(1, 0), Vector2d(1, 1e-7), Vector2d(2, 0)});
  });
  EXPECT_EQ(message.rfind("points: ", 0), 0u) << message;
  EXPECT_NE(message.find("points 1 and 2"), std::string::npos) << message;

  // 1e-6 m apart is still allowed.
  EXPECT_NO_THROW(Polyline({Vector2d(0, 0), Vector2d(1e-6, 0)}));
}

TEST(PolylineTest, StraightPreconditions) {
  EXPECT_EQ(InvalidArgumentMessage([] {
              Polyline::Straight({0, 0}, 0.0, 0.0);
            }).rfind("length: ", 0),
            0u);
  EXPECT_EQ(InvalidArgumentMessage([] {
              Polyline::Straight({0, 0}, 0.0, -5.0);
            }).rfind("length: ", 0),
            0u);
  EXPECT_EQ(InvalidArgumentMessage([] {
              Polyline::Straight({0, 0}, std::numeric_limits<double>::infinity(), 1.0);
            }).rfind("heading: ", 0),
            0u);
}

TEST(PolylineTest, ArcLengthIsCumulative) {
  const Polyline line({Vector2d(0, 0), Vector2d(3, 4), Vector2d(3, 10), Vector2d(-2, 10)});
  EXPECT_DOUBLE_EQ(line.length(), 5.0 + 6.0 + 5.0);
  const Polyline straight = Polyline::Straight({1, 2}, 0.3, 12.5);
  EXPECT_DOUBLE_EQ(straight.length(), 12.5);
  ASSERT_EQ(straight.points().size(), 2u);
  EXPECT_NEAR(straight.points()[1].x(), 1 + 12.5 * std::cos(0.3), 1e-12);
  EXPECT_NEAR(straight.points()[1].y(), 2 + 12.5 * std::sin(0.3), 1e-12);
}

TEST(PolylineTest, PointAndHeadingIncludingBeyondTheEnds) {
  const Polyline line({Vector2d(0, 0), Vector2d(10, 0), Vector2d(10, 10)});
  EXPECT_TRUE(line.PointAt(5.0).isApprox(Vector2d(5, 0)));
  EXPECT_TRUE(line.PointAt(10.0).isApprox(Vector2d(10, 0)));
  EXPECT_TRUE(line.PointAt(15.0).isApprox(Vector2d(10, 5)));
  EXPECT_TRUE(line.PointAt(0.0).isApprox(Vector2d(0, 0)));
  // Extensions continue the first and last segments.
  EXPECT_TRUE(line.PointAt(-3.0).isApprox(Vector2d(-3, 0)));
  EXPECT_TRUE(line.PointAt(23.0).isApprox(Vector2d(10, 13)));
  EXPECT_DOUBLE_EQ(line.HeadingAt(-3.0), 0.0);
  EXPECT_DOUBLE_EQ(line.HeadingAt(5.0), 0.0);
  EXPECT_DOUBLE_EQ(line.HeadingAt(15.0), kPi / 2);
  EXPECT_DOUBLE_EQ(line.HeadingAt(100.0), kPi / 2);
}

TEST(PolylineTest, SignOfDIsPositiveToTheLeft) {
  const Polyline east = Polyline::Straight({0, 0}, 0.0, 10.0);
  EXPECT_DOUBLE_EQ(east.Project({3, 2}).d, 2.0);
  EXPECT_DOUBLE_EQ(east.Project({3, -2}).d, -2.0);
  // Travelling west, left is -y.
  const Polyline west = Polyline::Straight({0, 0}, kPi, 10.0);
  EXPECT_NEAR(west.Project({-3, -2}).d, 2.0, 1e-12);
  EXPECT_NEAR(west.Project({-3, -2}).s, 3.0, 1e-12);
  EXPECT_NEAR(west.Project({-3, 2}).d, -2.0, 1e-12);
  // Outside a left turn is the right; the nearest point there is the vertex.
  const Polyline turn({Vector2d(0, 0), Vector2d(10, 0), Vector2d(10, 10)});
  const FrenetPoint corner = turn.Project({13, -4});
  EXPECT_NEAR(corner.s, 10.0, 1e-12);
  EXPECT_NEAR(corner.d, -5.0, 1e-12);
  EXPECT_NEAR(turn.Project({8, 1}).d, 1.0, 1e-12);  // inside: nearest is the first segment
  EXPECT_NEAR(turn.Project({8, 3}).d, 2.0, 1e-12);  // inside: nearest is the second segment
  EXPECT_NEAR(turn.Project({8, 3}).s, 13.0, 1e-12);
}

TEST(PolylineTest, StraightRoundTripsIncludingBeyondTheEnds) {
  const Vector2d start(-4.0, 7.0);
  const double heading = 0.7;
  const Polyline line = Polyline::Straight(start, heading, 30.0);
  const Vector2d u(std::cos(heading), std::sin(heading));
  const Vector2d left(-u.y(), u.x());
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> s_dist(-20.0, 50.0), d_dist(-10.0, 10.0);
  for (int i = 0; i < 500; ++i) {
    const FrenetPoint f{s_dist(rng), d_dist(rng)};
    const Vector2d p = line.ToCartesian(f);
    // Independent answer: the line through `start` along `heading`.
    EXPECT_LT((p - (start + f.s * u + f.d * left)).norm(), 1e-9);
    const FrenetPoint back = line.Project(p);
    EXPECT_NEAR(back.s, f.s, 1e-9);
    EXPECT_NEAR(back.d, f.d, 1e-9);
    EXPECT_LT((line.ToCartesian(back) - p).norm(), 1e-9);
  }
}

TEST(PolylineTest, ProjectBeyondTheEndsUsesTheExtensions) {
  const Polyline line({Vector2d(0, 0), Vector2d(10, 0), Vector2d(10, 10)});
  const FrenetPoint before = line.Project({-5, 2});
  EXPECT_NEAR(before.s, -5.0, 1e-12);
  EXPECT_NEAR(before.d, 2.0, 1e-12);
  const FrenetPoint after = line.Project({12, 25});
  EXPECT_NEAR(after.s, 35.0, 1e-12);
  EXPECT_NEAR(after.d, -2.0, 1e-12);
  EXPECT_LT((line.ToCartesian(after) - Vector2d(12, 25)).norm(), 1e-12);
}

// Points at angle phi and radius r near a sampled circle of radius R with angular step D. When the
// foot of the perpendicular lies on chord k (angles kD .. (k+1)D, a = phi - (k + 1/2)D):
//   s = (k + 1/2) L + r sin(a),  L = 2R sin(D/2),  d = R cos(D/2) - r cos(a),
// so |s - R phi| <= R (phi + D/2) D^2/24 + |r - R| |a| + r D^3/48 (chord versus arc, foot versus
// ray) and |d - (R - r)| <= max(r, R) (1 - cos(D/2)) (the sagitta). Outside the circle the nearest
// point may be a vertex instead; its angle is then within (r - R)/r tan(D/2) of phi, which keeps
// the s bound with |a| <= tan(D/2) and gives |d - (R - r)| <= max(r, R) tan^2(D/2) / 2.
struct CircleBounds {
  double s, d;
};
CircleBounds Bounds(double radius, double step, double phi, double r) {
  const double big = std::max(r, radius);
  return {radius * (phi + step / 2) * step * step / 24 + std::abs(r - radius) * std::tan(step / 2) +
              big * step * step * step / 48 + 1e-9,
          big * std::pow(std::tan(step / 2), 2) / 2 + 1e-9};
}

TEST(PolylineTest, SampledCircleMatchesArcLengthAndRadiusWithinDiscretisation) {
  const double radius = 50.0, sweep = 2.5;
  const int segments = 100;
  const double step = sweep / segments;
  const Polyline circle = SampledCircle(radius, sweep, segments);
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> phi_dist(0.05, sweep - 0.05), r_dist(40.0, 60.0);
  for (int i = 0; i < 2000; ++i) {
    const double phi = phi_dist(rng), r = r_dist(rng);
    const Vector2d p(r * std::sin(phi), -r * std::cos(phi));
    const FrenetPoint f = circle.Project(p);
    const CircleBounds bound = Bounds(radius, step, phi, r);
    EXPECT_NEAR(f.s, radius * phi, bound.s) << "phi " << phi << " r " << r;
    EXPECT_NEAR(f.d, radius - r, bound.d) << "phi " << phi << " r " << r;
  }
  // The bounds are tight enough to mean something: millimetres here.
  EXPECT_LT(Bounds(radius, step, sweep, radius).s, 0.005);
  EXPECT_LT(Bounds(radius, step, sweep, 60.0).d, 0.005);
}

TEST(PolylineTest, SampledCircleRoundTrips) {
  const double radius = 50.0, sweep = 2.5;
  const Polyline circle = SampledCircle(radius, sweep, 100);
  std::mt19937 rng(3);
  // Inside the chords every point has its foot on a chord, so Cartesian -> Frenet -> Cartesian is
  // exact, and so is the way back.
  std::uniform_real_distribution<double> phi_dist(0.0, sweep), r_dist(38.0, 49.9);
  for (int i = 0; i < 1000; ++i) {
    const double phi = phi_dist(rng), r = r_dist(rng);
    const Vector2d p(r * std::sin(phi), -r * std::cos(phi));
    const FrenetPoint f = circle.Project(p);
    const Vector2d q = circle.ToCartesian(f);
    EXPECT_LT((q - p).norm(), 1e-9) << "phi " << phi << " r " << r;
    const FrenetPoint g = circle.Project(q);
    EXPECT_NEAR(g.s, f.s, 1e-9);
    EXPECT_NEAR(g.d, f.d, 1e-9);
  }
  // Offsets to the outside of the turn (d < 0) stay nearest to the chord they were taken from, so
  // Frenet -> Cartesian -> Frenet is exact there for any s along the arc.
  std::uniform_real_distribution<double> s_dist(0.0, circle.length()), d_dist(-10.0, 0.0);
  for (int i = 0; i < 1000; ++i) {
    const FrenetPoint f{s_dist(rng), d_dist(rng)};
    const FrenetPoint back = circle.Project(circle.ToCartesian(f));
    EXPECT_NEAR(back.s, f.s, 1e-9);
    EXPECT_NEAR(back.d, f.d, 1e-9);
  }
}

TEST(PolylineTest, DistanceIsTheDistanceToTheNearestPoint) {
  const Polyline lines[] = {SampledCircle(30.0, 2.0, 40), Hairpin()};
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> x_dist(-20.0, 120.0), y_dist(-20.0, 40.0);
  for (const Polyline& line : lines) {
    for (int i = 0; i < 1000; ++i) {
      const Vector2d p(x_dist(rng), y_dist(rng));
      const FrenetPoint f = line.Project(p);
      EXPECT_NEAR(std::abs(f.d), DistanceToPolyline(line, p), 1e-9);
      EXPECT_NEAR((line.PointAt(f.s) - p).norm(), std::abs(f.d), 1e-9);
    }
  }
}

TEST(PolylineTest, HintGivesTheSameAnswerAsTheFullSearch) {
  const Polyline lines[] = {SampledCircle(30.0, 2.0, 40), Hairpin(),
                            Polyline::Straight({0, 0}, 0.2, 50.0)};
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> x_dist(-20.0, 120.0), y_dist(-20.0, 40.0);
  std::uniform_real_distribution<double> unit(0.0, 1.0), jitter(-3.0, 3.0);
  for (const Polyline& line : lines) {
    for (int i = 0; i < 2000; ++i) {
      const Vector2d p(x_dist(rng), y_dist(rng));
      const FrenetPoint full = line.Project(p);
      // Good hints (near the answer), arbitrary ones, and ones far off the ends.
      const double hints[] = {full.s + jitter(rng), unit(rng) * line.length(), -1e3, 1e6};
      for (double hint : hints) {
        const FrenetPoint hinted = line.Project(p, hint);
        EXPECT_EQ(hinted.s, full.s) << "hint " << hint;
        EXPECT_EQ(hinted.d, full.d) << "hint " << hint;
      }
    }
  }
}

TEST(PolylineTest, WrongHintOnAHairpinStillFindsTheNearestArm) {
  const Polyline hairpin = Hairpin();
  // 6 m above the outbound arm, 4 m below the return arm. A search around the hint on the
  // outbound arm finds a local minimum in the middle of its window.
  const Vector2d p(51.0, 6.0);
  const FrenetPoint f = hairpin.Project(p, 51.0);
  EXPECT_NEAR(f.d, 4.0, 1e-9);  // travelling -x, left is -y
  EXPECT_LT((hairpin.PointAt(f.s) - Vector2d(51.0, 10.0)).norm(), 1e-9);
  EXPECT_GT(f.s, 100.0);
}

TEST(PolylineTest, CurvatureOfSampledCircleIsOneOverRadius) {
  const double radius = 50.0, sweep = 2.5;
  const int segments = 100;
  const double step = sweep / segments;
  const Polyline left = SampledCircle(radius, sweep, segments);
  // Turn D over the chord length 2R sin(D/2): 1/R (1 + D^2/24 + ...).
  const double tolerance = step * step / 20 / radius;
  // The end vertices do not turn, so the half-segments at either end are straight.
  const double half_chord = radius * std::sin(step / 2);
  for (double s = half_chord + 0.01; s < left.length() - half_chord; s += 0.25) {
    EXPECT_NEAR(left.CurvatureAt(s), 1.0 / radius, tolerance) << s;
  }
  // Mirror image: clockwise, negative curvature.
  std::vector<Vector2d> mirrored = left.points();
  for (Vector2d& p : mirrored) p.y() = -p.y();
  const Polyline right(mirrored);
  EXPECT_NEAR(right.CurvatureAt(40.0), -1.0 / radius, tolerance);
  EXPECT_EQ(left.CurvatureAt(0.5 * half_chord), 0.0);
}

TEST(PolylineTest, CurvatureSpreadsTheTurnOverTheHalfSegments) {
  // A right angle between segments of 4 m and 6 m: pi/2 over their mean length 5 m, within
  // [2, 7) m (half of each segment around the vertex at s = 4).
  const Polyline turn({Vector2d(0, 0), Vector2d(4, 0), Vector2d(4, 6)});
  EXPECT_DOUBLE_EQ(turn.CurvatureAt(4.0), kPi / 2 / 5.0);
  EXPECT_DOUBLE_EQ(turn.CurvatureAt(2.0), kPi / 2 / 5.0);
  EXPECT_DOUBLE_EQ(turn.CurvatureAt(6.9), kPi / 2 / 5.0);
  EXPECT_EQ(turn.CurvatureAt(1.9), 0.0);
  EXPECT_EQ(turn.CurvatureAt(7.1), 0.0);
  EXPECT_EQ(turn.CurvatureAt(-10.0), 0.0);
  EXPECT_EQ(turn.CurvatureAt(50.0), 0.0);
  EXPECT_EQ(Polyline::Straight({0, 0}, 1.0, 10.0).CurvatureAt(5.0), 0.0);
  // Collinear vertices do not turn.
  const Polyline collinear({Vector2d(0, 0), Vector2d(1, 1), Vector2d(3, 3)});
  EXPECT_NEAR(collinear.CurvatureAt(1.5), 0.0, 1e-12);
}

TEST(PolylineTest, ProjectRejectsNonFinitePoints) {
  const Polyline line = Polyline::Straight({0, 0}, 0.0, 10.0);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(line.Project(Vector2d(nan, 0.0)), std::invalid_argument);
  EXPECT_THROW(line.Project(Vector2d(0.0, nan), 3.0), std::invalid_argument);
}

}  // namespace
}  // namespace mpdm
