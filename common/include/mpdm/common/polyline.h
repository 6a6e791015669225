#pragma once
// A 2-D polyline with arc-length parametrisation and Frenet projection. The road's reference line
// and every lane centre are polylines.
//
// Frenet convention: s is arc length from the first vertex, d the signed lateral offset, positive
// to the LEFT of the direction of travel. Beyond the ends the first and last segments are
// extended, so s < 0 and s > length() are valid.

#include <vector>

#include <Eigen/Core>

namespace mpdm {

struct FrenetPoint {
  double s = 0.0;
  double d = 0.0;
};

class Polyline {
 public:
  // Preconditions: at least two points, all finite, consecutive points at least 1e-6 m apart.
  explicit Polyline(std::vector<Eigen::Vector2d> points);

  // A straight line from `start` along `heading` (rad) of the given length (> 0).
  static Polyline Straight(const Eigen::Vector2d& start, double heading, double length);

  const std::vector<Eigen::Vector2d>& points() const { return points_; }
  double length() const { return s_.back(); }

  Eigen::Vector2d PointAt(double s) const;
  // Heading (rad, atan2 convention) of the segment holding s.
  double HeadingAt(double s) const;
  // Signed curvature (1/m, positive turning left) near s, from the turn angles at the vertices
  // spread over the adjacent half-segments; 0 on a straight line.
  double CurvatureAt(double s) const;

  // Nearest point on the (extended) polyline. O(log n) when `s_hint` is within a few segments of
  // the answer, O(n) otherwise.
  FrenetPoint Project(const Eigen::Vector2d& p) const;
  FrenetPoint Project(const Eigen::Vector2d& p, double s_hint) const;
  Eigen::Vector2d ToCartesian(const FrenetPoint& f) const;

 private:
  std::size_t SegmentAt(double s) const;
  FrenetPoint ProjectOnSegment(const Eigen::Vector2d& p, std::size_t i) const;

  std::vector<Eigen::Vector2d> points_;
  std::vector<double> s_;  // cumulative arc length at each vertex
};

}  // namespace mpdm
