#include "mpdm/viz/image.h"

#include <cairo.h>

#include <array>
#include <cstring>
#include <stdexcept>

#include "cairo_canvas.h"
#include "mpdm/common/error.h"

namespace mpdm::viz {
namespace {

constexpr int kMaxSide = 16384;

std::uint32_t Pack(Color c) {
  const auto pre = [&](std::uint8_t v) -> std::uint32_t { return (v * c.a + 127) / 255; };
  return (std::uint32_t{c.a} << 24) | (pre(c.r) << 16) | (pre(c.g) << 8) | pre(c.b);
}

Color Unpack(std::uint32_t p) {
  const std::uint32_t a = p >> 24;
  const auto un = [&](std::uint32_t v) -> std::uint8_t {
    return static_cast<std::uint8_t>(a == 0 ? 0 : (v * 255 + a / 2) / a);
  };
  return {un((p >> 16) & 0xff), un((p >> 8) & 0xff), un(p & 0xff), static_cast<std::uint8_t>(a)};
}

}  // namespace

Color PaletteColor(int index) {
  static constexpr std::array<Color, 10> kTab10 = {{{31, 119, 180, 255},
                                                    {255, 127, 14, 255},
                                                    {44, 160, 44, 255},
                                                    {214, 39, 40, 255},
                                                    {148, 103, 189, 255},
                                                    {140, 86, 75, 255},
                                                    {227, 119, 194, 255},
                                                    {127, 127, 127, 255},
                                                    {188, 189, 34, 255},
                                                    {23, 190, 207, 255}}};
  const int n = static_cast<int>(kTab10.size());
  return kTab10[static_cast<std::size_t>(((index % n) + n) % n)];
}

Color BehaviorColor(int index) {
  // LK green, LCL blue, LCR orange: distinct from the ego red and from each other in colour-blind
  // vision as well (blue/orange).
  static constexpr std::array<Color, 3> kColors = {
      {{44, 160, 44, 255}, {31, 119, 180, 255}, {255, 127, 14, 255}}};
  MPDM_CHECK_ARGUMENT(index >= 0 && index < 3, "behaviour index", "must be 0 (LK), 1 or 2");
  return kColors[static_cast<std::size_t>(index)];
}

Image::Image(int width, int height, Color fill) : width_(width), height_(height) {
  MPDM_CHECK_ARGUMENT(width >= 1 && width <= kMaxSide, "image width",
                      "must be in 1..16384, got " + std::to_string(width));
  MPDM_CHECK_ARGUMENT(height >= 1 && height <= kMaxSide, "image height",
                      "must be in 1..16384, got " + std::to_string(height));
  pixels_.assign(static_cast<std::size_t>(width) * static_cast<std::size_t>(height), Pack(fill));
}

void Image::CheckPixel(int x, int y) const {
  if (x < 0 || x >= width_ || y < 0 || y >= height_) {
    throw std::out_of_range("image pixel (" + std::to_string(x) + ", " + std::to_string(y) +
                            ") outside " + std::to_string(width_) + " x " +
                            std::to_string(height_));
  }
}

Color Image::At(int x, int y) const {
  CheckPixel(x, y);
  return Unpack(pixels_[static_cast<std::size_t>(y) * static_cast<std::size_t>(width_) +
                        static_cast<std::size_t>(x)]);
}

void Image::Set(int x, int y, Color c) {
  CheckPixel(x, y);
  pixels_[static_cast<std::size_t>(y) * static_cast<std::size_t>(width_) +
          static_cast<std::size_t>(x)] = Pack(c);
}

void Image::SavePng(const std::string& path) const {
  // cairo only reads the pixels here; the const_cast never leads to a write.
  cairo_surface_t* s = cairo_image_surface_create_for_data(
      reinterpret_cast<unsigned char*>(const_cast<std::uint32_t*>(pixels_.data())),
      CAIRO_FORMAT_ARGB32, width_, height_, width_ * 4);
  const cairo_status_t status = cairo_surface_write_to_png(s, path.c_str());
  cairo_surface_destroy(s);
  if (status != CAIRO_STATUS_SUCCESS) {
    throw FileError(path, 0, std::string("cannot write PNG: ") + cairo_status_to_string(status));
  }
}

Image Image::ReadPng(const std::string& path) {
  cairo_surface_t* s = cairo_image_surface_create_from_png(path.c_str());
  const cairo_status_t status = cairo_surface_status(s);
  if (status != CAIRO_STATUS_SUCCESS) {
    cairo_surface_destroy(s);
    throw FileError(path, 0, std::string("cannot read PNG: ") + cairo_status_to_string(status));
  }
  Image out(cairo_image_surface_get_width(s), cairo_image_surface_get_height(s));
  // Draw rather than copy: the file may have come in as RGB24 or A8, whose layouts differ.
  std::fill(out.pixels_.begin(), out.pixels_.end(), 0u);
  {
    internal::Canvas canvas(out);
    cairo_set_source_surface(canvas.cr(), s, 0, 0);
    cairo_set_operator(canvas.cr(), CAIRO_OPERATOR_SOURCE);
    cairo_paint(canvas.cr());
  }
  cairo_surface_destroy(s);
  return out;
}

namespace internal {

Canvas::Canvas(Image& image)
    : surface_(cairo_image_surface_create_for_data(
          reinterpret_cast<unsigned char*>(image.argb32().data()), CAIRO_FORMAT_ARGB32,
          image.width(), image.height(), image.width() * 4)),
      cr_(cairo_create(surface_)) {}

Canvas::~Canvas() {
  cairo_destroy(cr_);
  cairo_surface_flush(surface_);
  cairo_surface_destroy(surface_);
}

void SetColor(cairo_t* cr, Color c, double alpha) {
  cairo_set_source_rgba(cr, c.r / 255.0, c.g / 255.0, c.b / 255.0, c.a / 255.0 * alpha);
}

namespace {
void SelectFont(cairo_t* cr, const TextStyle& style) {
  cairo_select_font_face(cr, style.monospace ? "DejaVu Sans Mono" : "DejaVu Sans",
                         CAIRO_FONT_SLANT_NORMAL,
                         style.bold ? CAIRO_FONT_WEIGHT_BOLD : CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, style.size);
}
}  // namespace

double TextWidth(cairo_t* cr, const std::string& text, const TextStyle& style) {
  SelectFont(cr, style);
  cairo_text_extents_t e;
  cairo_text_extents(cr, text.c_str(), &e);
  return e.x_advance;
}

void DrawText(cairo_t* cr, double x, double y, const std::string& text, const TextStyle& style) {
  if (text.empty()) return;
  SelectFont(cr, style);
  cairo_text_extents_t e;
  cairo_text_extents(cr, text.c_str(), &e);
  cairo_font_extents_t fe;
  cairo_font_extents(cr, &fe);
  double dx = 0, dy = 0;
  switch (style.h) {
    case HAlign::kLeft:
      break;
    case HAlign::kCenter:
      dx = -e.x_advance / 2;
      break;
    case HAlign::kRight:
      dx = -e.x_advance;
      break;
  }
  // Vertical alignment by the font's ascent/descent, not the glyphs', so that labels of one row
  // share a baseline whatever their letters.
  switch (style.v) {
    case VAlign::kTop:
      dy = fe.ascent;
      break;
    case VAlign::kMiddle:
      dy = (fe.ascent - fe.descent) / 2;
      break;
    case VAlign::kBaseline:
      break;
    case VAlign::kBottom:
      dy = -fe.descent;
      break;
  }
  cairo_save(cr);
  cairo_translate(cr, x, y);
  cairo_rotate(cr, -style.angle);
  SetColor(cr, style.color);
  cairo_move_to(cr, dx, dy);
  cairo_show_text(cr, text.c_str());
  cairo_restore(cr);
}

}  // namespace internal
}  // namespace mpdm::viz
