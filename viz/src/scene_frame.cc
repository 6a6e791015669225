#include "mpdm/viz/scene_frame.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "cairo_canvas.h"
#include "mpdm/common/error.h"

namespace mpdm::viz {
namespace {

using internal::DrawText;
using internal::HAlign;
using internal::SetColor;
using internal::VAlign;

// Behaviour arrows, in metres from the front of the box in its own frame: the straight one ends
// 10 m ahead, the lane-change ones 8 m ahead and 3 m to the side (most of a lane).
constexpr double kArrowAhead = 10, kArrowTurnAhead = 8, kArrowTurnSide = 3;
constexpr double kArrowWidthPx = 3, kArrowHeadPx = 9;
// Lane dividers: 3 m dashes with 9 m gaps (the US 10 ft / 30 ft pattern).
constexpr double kDash = 3, kDashGap = 9;

struct Camera {
  Eigen::Vector2d center;
  double sx, sy;  // px per m
  double w, h;    // px
  Eigen::Vector2d operator()(const Eigen::Vector2d& p) const {
    return {w / 2 + (p.x() - center.x()) * sx, h / 2 - (p.y() - center.y()) * sy};
  }
};

Color RoleColor(VehicleRole role) {
  switch (role) {
    case VehicleRole::kEgo:
      return kEgoColor;
    case VehicleRole::kHighlighted:
      return kHighlightedColor;
    case VehicleRole::kGhost:
      return kGhostColor;
    case VehicleRole::kOther:
      break;
  }
  return kOtherColor;
}

void Polyline(cairo_t* cr, const Camera& cam, const std::vector<Eigen::Vector2d>& pts) {
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const Eigen::Vector2d p = cam(pts[i]);
    if (i == 0) {
      cairo_move_to(cr, p.x(), p.y());
    } else {
      cairo_line_to(cr, p.x(), p.y());
    }
  }
}

// A point of the vehicle's own frame (x ahead, y left; m) in world metres.
Eigen::Vector2d Body(const VehicleBox& v, double ahead, double left) {
  const double c = std::cos(v.heading), s = std::sin(v.heading);
  return {v.x + c * ahead - s * left, v.y + s * ahead + c * left};
}

std::string VehicleName(const VehicleBox& v, std::size_t i) {
  return "frame vehicle " + std::to_string(i) + (v.label.empty() ? "" : " ('" + v.label + "')");
}

void CheckVehicle(const VehicleBox& v, std::size_t i) {
  MPDM_CHECK_ARGUMENT(std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.heading),
                      VehicleName(v, i), "pose must be finite");
  MPDM_CHECK_ARGUMENT(
      std::isfinite(v.length) && v.length > 0 && std::isfinite(v.width) && v.width > 0,
      VehicleName(v, i), "length and width must be positive and finite");
}

// Whether anything of the vehicle (box, arrows) can be in the image.
bool Visible(const VehicleBox& v, const Camera& cam) {
  const double reach = v.length / 2 + kArrowAhead;
  const Eigen::Vector2d c = cam({v.x, v.y});
  const double rx = reach * cam.sx + 60, ry = reach * cam.sy + 40;  // + labels
  return c.x() + rx >= 0 && c.x() - rx <= cam.w && c.y() + ry >= 0 && c.y() - ry <= cam.h;
}

void DrawArrow(cairo_t* cr, const Eigen::Vector2d& from, const Eigen::Vector2d& to, Color color,
               double alpha) {
  const Eigen::Vector2d d = to - from;
  const double len = d.norm();
  if (len < 1e-6 || alpha <= 0) return;
  const Eigen::Vector2d u = d / len, n(-u.y(), u.x());
  const Eigen::Vector2d base = to - u * kArrowHeadPx;
  // One path (shaft as a quad + head), filled once, so that the translucent parts do not overlap
  // themselves and the opacity is exactly the likelihood.
  const double hw = kArrowWidthPx / 2;
  const Eigen::Vector2d pts[] = {from + n * hw,
                                 base + n * hw,
                                 base + n * kArrowHeadPx * 0.6,
                                 to,
                                 base - n * kArrowHeadPx * 0.6,
                                 base - n * hw,
                                 from - n * hw};
  cairo_move_to(cr, pts[0].x(), pts[0].y());
  for (const Eigen::Vector2d& p : pts) cairo_line_to(cr, p.x(), p.y());
  cairo_close_path(cr);
  SetColor(cr, color, alpha);
  cairo_fill(cr);
}

void DrawVehicle(cairo_t* cr, const Camera& cam, const VehicleBox& v) {
  const double hl = v.length / 2, hw = v.width / 2;
  const Eigen::Vector2d corners[] = {cam(Body(v, hl, hw)), cam(Body(v, hl, -hw)),
                                     cam(Body(v, -hl, -hw)), cam(Body(v, -hl, hw))};
  cairo_move_to(cr, corners[0].x(), corners[0].y());
  for (const Eigen::Vector2d& p : corners) cairo_line_to(cr, p.x(), p.y());
  cairo_close_path(cr);
  SetColor(cr, RoleColor(v.role));
  cairo_fill_preserve(cr);
  SetColor(cr, {30, 30, 30, 255});
  cairo_set_line_width(cr, 1);
  cairo_stroke(cr);
  // The windscreen, a quarter of the length behind the front, shows which end is ahead.
  const Eigen::Vector2d w0 = cam(Body(v, hl * 0.45, hw * 0.8)),
                        w1 = cam(Body(v, hl * 0.45, -hw * 0.8));
  cairo_move_to(cr, w0.x(), w0.y());
  cairo_line_to(cr, w1.x(), w1.y());
  SetColor(cr, kWhite, 0.8);
  cairo_set_line_width(cr, 2);
  cairo_stroke(cr);

  if (v.behavior) {
    const std::array<Eigen::Vector2d, 3> ends = {Body(v, hl + kArrowAhead, 0),
                                                 Body(v, hl + kArrowTurnAhead, kArrowTurnSide),
                                                 Body(v, hl + kArrowTurnAhead, -kArrowTurnSide)};
    const Eigen::Vector2d from = cam(Body(v, hl + 0.5, 0));
    for (int k = 0; k < 3; ++k) {
      const double p = std::clamp((*v.behavior)[static_cast<std::size_t>(k)], 0.0, 1.0);
      DrawArrow(cr, from, cam(ends[static_cast<std::size_t>(k)]), BehaviorColor(k),
                std::isnan(p) ? 0.0 : p);
    }
  }

  double top = corners[0].y();
  for (const Eigen::Vector2d& p : corners) top = std::min(top, p.y());
  const Eigen::Vector2d c = cam({v.x, v.y});
  if (v.ground_truth) {
    double r = 0;
    for (const Eigen::Vector2d& p : corners) r = std::max(r, (p - c).norm());
    cairo_new_sub_path(cr);
    cairo_arc(cr, c.x(), c.y(), r + 4, 0, 2 * std::numbers::pi);
    SetColor(cr, {20, 20, 20, 255});
    cairo_set_line_width(cr, 2);
    cairo_stroke(cr);
    top = std::min(top, c.y() - r - 4);
  }
  if (!v.label.empty()) {
    DrawText(cr, c.x(), top - 2, v.label,
             {.size = 10, .color = {20, 20, 20, 255}, .h = HAlign::kCenter, .v = VAlign::kBottom});
    top -= 13;
  }
  if (v.ground_truth && !v.ground_truth->empty()) {
    const internal::TextStyle style{
        .size = 10, .bold = true, .h = HAlign::kCenter, .v = VAlign::kBottom};
    const double tw = internal::TextWidth(cr, *v.ground_truth, style);
    cairo_rectangle(cr, c.x() - tw / 2 - 3, top - 15, tw + 6, 14);
    SetColor(cr, {255, 217, 47, 255});
    cairo_fill(cr);
    DrawText(cr, c.x(), top - 3, *v.ground_truth, style);
  }
}

void DrawInfo(cairo_t* cr, const std::vector<std::string>& lines) {
  if (lines.empty()) return;
  const internal::TextStyle style{.size = 12, .monospace = true, .v = VAlign::kTop};
  double w = 0;
  for (const std::string& s : lines) w = std::max(w, internal::TextWidth(cr, s, style));
  const double row = 15, pad = 6;
  cairo_rectangle(cr, 6, 6, w + 2 * pad, row * static_cast<double>(lines.size()) + 2 * pad - 2);
  SetColor(cr, kWhite, 0.85);
  cairo_fill_preserve(cr);
  SetColor(cr, {160, 160, 160, 255});
  cairo_set_line_width(cr, 1);
  cairo_stroke(cr);
  for (std::size_t i = 0; i < lines.size(); ++i)
    DrawText(cr, 6 + pad, 6 + pad + row * static_cast<double>(i), lines[i], style);
}

}  // namespace

Image RenderSceneFrame(const SceneFrame& frame, const ViewOptions& view) {
  MPDM_CHECK_ARGUMENT(std::isfinite(view.window_length) && view.window_length > 0,
                      "view window_length", "must be positive and finite");
  MPDM_CHECK_ARGUMENT(std::isfinite(view.window_width) && view.window_width > 0,
                      "view window_width", "must be positive and finite");
  MPDM_CHECK_ARGUMENT(view.center.allFinite(), "view center", "must be finite");
  for (std::size_t i = 0; i < frame.vehicles.size(); ++i) CheckVehicle(frame.vehicles[i], i);
  Image image(view.width_px, view.height_px, kRoadColor);
  const Camera cam{view.center, view.width_px / view.window_length,
                   view.height_px / view.window_width, static_cast<double>(view.width_px),
                   static_cast<double>(view.height_px)};
  internal::Canvas canvas(image);  // flushed into `image` when it goes out of scope
  cairo_t* cr = canvas.cr();
  cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);

  for (const LaneLine& line : frame.lane_lines) {
    if (line.points.size() < 2) continue;
    Polyline(cr, cam, line.points);
    SetColor(cr, kLaneLineColor);
    if (line.style == LineStyle::kDashed) {
      const double dash[] = {kDash * cam.sx, kDashGap * cam.sx};
      cairo_set_dash(cr, dash, 2, 0);
      cairo_set_line_width(cr, 1.5);
    } else {
      cairo_set_line_width(cr, 2.5);
    }
    cairo_stroke(cr);
    cairo_set_dash(cr, nullptr, 0, 0);
  }
  for (const std::vector<Eigen::Vector2d>& alt : frame.alternatives) {
    if (alt.size() < 2) continue;
    Polyline(cr, cam, alt);
    SetColor(cr, kPlanColor, 0.3);
    cairo_set_line_width(cr, 1.5);
    cairo_stroke(cr);
  }
  if (frame.ego_plan.size() >= 2) {
    Polyline(cr, cam, frame.ego_plan);
    SetColor(cr, kPlanColor, 0.9);
    cairo_set_line_width(cr, 3);
    cairo_stroke(cr);
  }
  // Others first so that the ego is never hidden under a neighbour's arrows.
  for (const bool ego_pass : {false, true}) {
    for (const VehicleBox& v : frame.vehicles) {
      if ((v.role == VehicleRole::kEgo) != ego_pass || !Visible(v, cam)) continue;
      DrawVehicle(cr, cam, v);
    }
  }
  if (view.draw_info_panel) DrawInfo(cr, frame.info);
  cairo_surface_flush(cairo_get_target(cr));
  return image;
}

}  // namespace mpdm::viz
