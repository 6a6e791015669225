#pragma once
// A 2-D polyline with arc-length parametrisation and Frenet projection. The road's reference line
// and every lane centre are polylines.
//
// Frenet convention: s is arc length from the first vertex, d the signed lateral offset, positive
// to the LEFT of the direction of travel. Beyond the ends the first and last segments are
// extended, so s < 0 and s > length() are valid.

#include <cmath>
#include <cstdint>
#include <numbers>
#include <vector>

#include <Eigen/Core>

namespace mpdm {

// `a` wrapped into [-pi, pi] (std::remainder's result). An angle already in range is returned as
// it is without the call: the simulation wraps a relative heading per vehicle-step, nearly always
// in range, and std::remainder was 7 % of a world step.
inline double WrapAngle(double a) {
  return a > std::numbers::pi || a < -std::numbers::pi ? std::remainder(a, 2.0 * std::numbers::pi)
                                                       : a;
}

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

  // Nearest point on the (extended) polyline; ties go to the earlier segment. Both overloads give
  // the same exact answer. O(log n) when `s_hint` is within a few segments of the answer (and
  // typically also without a hint), O(n) at worst.
  FrenetPoint Project(const Eigen::Vector2d& p) const;
  FrenetPoint Project(const Eigen::Vector2d& p, double s_hint) const;
  Eigen::Vector2d ToCartesian(const FrenetPoint& f) const;

 private:
  // A binary tree of bounding boxes over runs of segments. Project starts from the segments
  // around the hint and then searches only the runs whose box is nearer than the best answer so
  // far, so it returns the exact nearest point even when the hint is wrong (a road bending back on
  // itself). Each box is aligned with its run's chord, which keeps it about as thin as the run's
  // sagitta, so along a road almost every other run is pruned by one box test.
  struct BoxNode {
    Eigen::Vector2d origin, axis;        // the run's first point and unit chord direction
    double min_u, max_u, min_v, max_v;   // extent along and across `axis`
    std::uint32_t first, last;           // segments [first, last)
    std::int32_t left = -1, right = -1;  // children; -1 for a leaf
  };
  struct Nearest;

  std::size_t SegmentAt(double s) const;
  FrenetPoint ProjectOnSegment(const Eigen::Vector2d& p, std::size_t i) const;
  void Consider(const Eigen::Vector2d& p, std::size_t i, Nearest* best) const;
  double BoxDistance2(const BoxNode& node, const Eigen::Vector2d& p) const;
  void Search(std::int32_t node, double box_distance2, const Eigen::Vector2d& p,
              Nearest* best) const;
  std::int32_t BuildTree(std::size_t first, std::size_t last);

  std::vector<Eigen::Vector2d> points_;
  std::vector<double> s_;      // cumulative arc length at each vertex
  std::vector<BoxNode> tree_;  // root at index 0
};

}  // namespace mpdm
