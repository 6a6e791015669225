#include "mpdm/common/polyline.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>
#include <utility>

#include "mpdm/common/error.h"

namespace mpdm {

namespace {

constexpr double kMinSpacing = 1e-6;  // m between consecutive points
constexpr std::size_t kLeafSegments = 4;
// Boxes are padded so that rounding in the box distance can never prune a segment whose own
// (differently rounded) distance ties the best one.
constexpr double kBoxPadding = 1e-7;

double Cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return a.x() * b.y() - a.y() * b.x();
}

struct SegmentHit {
  double t;   // 0 at the segment's start, 1 at its end
  double d2;  // squared distance
};

// The first segment extends backwards and the last forwards without bound; the others are
// clamped to their end points.
SegmentHit HitSegment(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& p,
                      bool extend_back, bool extend_forward) {
  const Eigen::Vector2d ab = b - a;
  double t = (p - a).dot(ab) / ab.squaredNorm();
  if (!extend_back) t = std::max(t, 0.0);
  if (!extend_forward) t = std::min(t, 1.0);
  return {t, (p - (a + t * ab)).squaredNorm()};
}

}  // namespace

struct Polyline::Nearest {
  double d2 = std::numeric_limits<double>::infinity();
  std::size_t segment = std::numeric_limits<std::size_t>::max();
};

Polyline::Polyline(std::vector<Eigen::Vector2d> points) : points_(std::move(points)) {
  MPDM_CHECK_ARGUMENT(
      points_.size() >= 2, "points",
      "a polyline needs at least two points, got " + std::to_string(points_.size()));
  MPDM_CHECK_ARGUMENT(points_.size() - 1 < std::numeric_limits<std::uint32_t>::max(), "points",
                      "too many points");
  s_.reserve(points_.size());
  s_.push_back(0.0);
  for (std::size_t i = 0; i < points_.size(); ++i) {
    MPDM_CHECK_ARGUMENT(points_[i].allFinite(), "points",
                        "point " + std::to_string(i) + " is not finite (" +
                            FormatNumber(points_[i].x()) + ", " + FormatNumber(points_[i].y()) +
                            ")");
    if (i == 0) continue;
    const double gap = (points_[i] - points_[i - 1]).norm();
    MPDM_CHECK_ARGUMENT(gap >= kMinSpacing, "points",
                        "points " + std::to_string(i - 1) + " and " + std::to_string(i) + " are " +
                            FormatNumber(gap) + " m apart, less than the minimum " +
                            FormatNumber(kMinSpacing) + " m");
    s_.push_back(s_.back() + gap);
  }
  const std::size_t segments = points_.size() - 1;
  tree_.reserve(4 * (segments / kLeafSegments) + 1);
  BuildTree(0, segments);
}

Polyline Polyline::Straight(const Eigen::Vector2d& start, double heading, double length) {
  MPDM_CHECK_ARGUMENT(std::isfinite(heading), "heading",
                      "must be finite, got " + FormatNumber(heading));
  MPDM_CHECK_ARGUMENT(std::isfinite(length) && length > 0.0, "length",
                      "must be positive and finite, got " + FormatNumber(length));
  return Polyline({start, start + length * Eigen::Vector2d(std::cos(heading), std::sin(heading))});
}

std::int32_t Polyline::BuildTree(std::size_t first, std::size_t last) {
  BoxNode node{};
  node.origin = points_[first];
  Eigen::Vector2d chord = points_[last] - points_[first];
  // A run that closes on itself has no chord; any direction bounds it, the first segment's will do.
  if (chord.norm() < kMinSpacing) chord = points_[first + 1] - points_[first];
  node.axis = chord.normalized();
  node.min_u = node.min_v = std::numeric_limits<double>::infinity();
  node.max_u = node.max_v = -std::numeric_limits<double>::infinity();
  for (std::size_t i = first; i <= last; ++i) {
    const Eigen::Vector2d q = points_[i] - node.origin;
    const double u = q.dot(node.axis), v = Cross(node.axis, q);
    node.min_u = std::min(node.min_u, u);
    node.max_u = std::max(node.max_u, u);
    node.min_v = std::min(node.min_v, v);
    node.max_v = std::max(node.max_v, v);
  }
  node.min_u -= kBoxPadding;
  node.min_v -= kBoxPadding;
  node.max_u += kBoxPadding;
  node.max_v += kBoxPadding;
  node.first = static_cast<std::uint32_t>(first);
  node.last = static_cast<std::uint32_t>(last);
  const auto index = static_cast<std::int32_t>(tree_.size());
  tree_.push_back(node);
  if (last - first > kLeafSegments) {
    const std::size_t mid = first + (last - first) / 2;
    const std::int32_t left = BuildTree(first, mid);
    const std::int32_t right = BuildTree(mid, last);
    tree_[static_cast<std::size_t>(index)].left = left;
    tree_[static_cast<std::size_t>(index)].right = right;
  }
  return index;
}

std::size_t Polyline::SegmentAt(double s) const {
  // Searching s_[1 .. n-2] maps s < s_[1] (including s < 0) to segment 0 and s >= s_[n-2]
  // (including s > length() and NaN) to the last segment.
  const auto it = std::upper_bound(s_.begin() + 1, s_.end() - 1, s);
  return static_cast<std::size_t>(it - (s_.begin() + 1));
}

Eigen::Vector2d Polyline::PointAt(double s) const {
  const std::size_t i = SegmentAt(s);
  const double t = (s - s_[i]) / (s_[i + 1] - s_[i]);
  return points_[i] + t * (points_[i + 1] - points_[i]);
}

double Polyline::HeadingAt(double s) const {
  const std::size_t i = SegmentAt(s);
  const Eigen::Vector2d ab = points_[i + 1] - points_[i];
  return std::atan2(ab.y(), ab.x());
}

double Polyline::CurvatureAt(double s) const {
  const std::size_t n = points_.size();
  const std::size_t i = SegmentAt(s);
  // Each vertex owns the half-segments either side of it.
  const std::size_t v = s < 0.5 * (s_[i] + s_[i + 1]) ? i : i + 1;
  // The end vertices do not turn, and the extensions beyond them are straight.
  if (v == 0 || v == n - 1) return 0.0;
  const Eigen::Vector2d in = points_[v] - points_[v - 1];
  const Eigen::Vector2d out = points_[v + 1] - points_[v];
  const double turn = std::atan2(Cross(in, out), in.dot(out));
  return turn / (0.5 * (s_[v + 1] - s_[v - 1]));
}

FrenetPoint Polyline::ProjectOnSegment(const Eigen::Vector2d& p, std::size_t i) const {
  const std::size_t last = points_.size() - 2;
  const Eigen::Vector2d& a = points_[i];
  const Eigen::Vector2d& b = points_[i + 1];
  const SegmentHit hit = HitSegment(a, b, p, i == 0, i == last);
  const Eigen::Vector2d ab = b - a;
  const double length = s_[i + 1] - s_[i];
  FrenetPoint f;
  f.s = s_[i] + hit.t * length;
  const double cross = Cross(ab, p - a);
  const bool at_vertex = (hit.t <= 0.0 && i > 0) || (hit.t >= 1.0 && i < last);
  if (!at_vertex) {
    f.d = cross / ab.norm();
    return f;
  }
  // At a vertex (or on an extension, where this is the same thing) d is the distance to the
  // vertex. Outside a corner the point lies on the same side of both adjacent segments, so either
  // decides the sign; the neighbour decides only when p lies on this segment's own line.
  double side = cross;
  if (side == 0.0 && hit.t <= 0.0 && i > 0) {
    side = Cross(a - points_[i - 1], p - points_[i - 1]);
  } else if (side == 0.0 && hit.t >= 1.0 && i < last) {
    side = Cross(points_[i + 2] - b, p - b);
  }
  const double distance = std::sqrt(hit.d2);
  f.d = side < 0.0 ? -distance : distance;
  return f;
}

void Polyline::Consider(const Eigen::Vector2d& p, std::size_t i, Nearest* best) const {
  const SegmentHit hit = HitSegment(points_[i], points_[i + 1], p, i == 0, i == points_.size() - 2);
  // Ties go to the lowest segment so that every search order gives the same answer.
  if (hit.d2 < best->d2 || (hit.d2 == best->d2 && i < best->segment)) {
    best->d2 = hit.d2;
    best->segment = i;
  }
}

double Polyline::BoxDistance2(const BoxNode& node, const Eigen::Vector2d& p) const {
  const Eigen::Vector2d q = p - node.origin;
  const double u = q.dot(node.axis), v = Cross(node.axis, q);
  const double du = std::max({node.min_u - u, 0.0, u - node.max_u});
  const double dv = std::max({node.min_v - v, 0.0, v - node.max_v});
  return du * du + dv * dv;
}

void Polyline::Search(std::int32_t index, double box_distance2, const Eigen::Vector2d& p,
                      Nearest* best) const {
  if (box_distance2 > best->d2) return;
  const BoxNode& node = tree_[static_cast<std::size_t>(index)];
  if (node.left < 0) {
    for (std::size_t i = node.first; i < node.last; ++i) Consider(p, i, best);
    return;
  }
  const double left = BoxDistance2(tree_[static_cast<std::size_t>(node.left)], p);
  const double right = BoxDistance2(tree_[static_cast<std::size_t>(node.right)], p);
  // Nearer child first: its answer prunes more of the other.
  if (left <= right) {
    Search(node.left, left, p, best);
    Search(node.right, right, p, best);
  } else {
    Search(node.right, right, p, best);
    Search(node.left, left, p, best);
  }
}

FrenetPoint Polyline::Project(const Eigen::Vector2d& p) const {
  MPDM_CHECK_ARGUMENT(p.allFinite(), "p", "point to project is not finite");
  Nearest best;
  // The boxes bound only the finite part of the end segments, so their extensions are checked
  // directly.
  Consider(p, 0, &best);
  Consider(p, points_.size() - 2, &best);
  Search(0, BoxDistance2(tree_.front(), p), p, &best);
  return ProjectOnSegment(p, best.segment);
}

FrenetPoint Polyline::Project(const Eigen::Vector2d& p, double s_hint) const {
  MPDM_CHECK_ARGUMENT(p.allFinite(), "p", "point to project is not finite");
  const std::size_t hint = SegmentAt(s_hint);
  // Walk down to the leaf holding the hint by index alone, remembering the subtrees passed by.
  // Depth is at most 32 since there are fewer than 2^32 segments.
  std::array<std::int32_t, 64> passed{};
  std::size_t depth = 0;
  std::int32_t index = 0;
  while (tree_[static_cast<std::size_t>(index)].left >= 0) {
    const BoxNode& node = tree_[static_cast<std::size_t>(index)];
    const bool go_left = hint < tree_[static_cast<std::size_t>(node.left)].last;
    passed[depth++] = go_left ? node.right : node.left;
    index = go_left ? node.left : node.right;
  }
  Nearest best;
  const BoxNode& leaf = tree_[static_cast<std::size_t>(index)];
  for (std::size_t i = leaf.first; i < leaf.last; ++i) Consider(p, i, &best);
  if (leaf.first > 0) Consider(p, leaf.first - 1, &best);
  if (leaf.last < points_.size() - 1) Consider(p, leaf.last, &best);
  Consider(p, 0, &best);
  Consider(p, points_.size() - 2, &best);
  // Innermost subtrees first: with a good hint each is pruned by a single box test; with a bad one
  // (the hint on the other arm of a hairpin) the search still reaches the true nearest point.
  while (depth > 0) {
    const std::int32_t other = passed[--depth];
    Search(other, BoxDistance2(tree_[static_cast<std::size_t>(other)], p), p, &best);
  }
  return ProjectOnSegment(p, best.segment);
}

Eigen::Vector2d Polyline::ToCartesian(const FrenetPoint& f) const {
  const std::size_t i = SegmentAt(f.s);
  const Eigen::Vector2d u = (points_[i + 1] - points_[i]) / (s_[i + 1] - s_[i]);
  const double t = (f.s - s_[i]) / (s_[i + 1] - s_[i]);
  return points_[i] + t * (points_[i + 1] - points_[i]) + f.d * Eigen::Vector2d(-u.y(), u.x());
}

}  // namespace mpdm
