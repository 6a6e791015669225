#pragma once
// Private to viz: a cairo context drawing straight into an Image, and the text and colour helpers
// that the plot and frame renderers share.

#include <cairo.h>

#include <string>

#include "mpdm/viz/image.h"

namespace mpdm::viz::internal {

class Canvas {
 public:
  explicit Canvas(Image& image);
  ~Canvas();
  Canvas(const Canvas&) = delete;
  Canvas& operator=(const Canvas&) = delete;

  cairo_t* cr() const { return cr_; }

 private:
  cairo_surface_t* surface_;
  cairo_t* cr_;
};

void SetColor(cairo_t* cr, Color c, double alpha = 1.0);

enum class HAlign { kLeft, kCenter, kRight };
enum class VAlign { kTop, kMiddle, kBaseline, kBottom };

struct TextStyle {
  double size = 12;  // px
  bool bold = false;
  bool monospace = false;
  Color color = kBlack;
  HAlign h = HAlign::kLeft;
  VAlign v = VAlign::kBaseline;
  double angle = 0;  // rad, counter-clockwise on screen (pi/2: reading upwards)
};

// Width of the text in px at the style's size.
double TextWidth(cairo_t* cr, const std::string& text, const TextStyle& style);
// Draws text anchored at (x, y) by the alignment (after rotation about the anchor).
void DrawText(cairo_t* cr, double x, double y, const std::string& text, const TextStyle& style);

}  // namespace mpdm::viz::internal
