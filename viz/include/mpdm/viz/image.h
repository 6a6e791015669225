#pragma once
// An RGBA raster that every drawing of the module renders into (plots, bird's-eye frames) and
// that the PNG and GIF writers read. The pixels are kept in cairo's ARGB32 layout so that cairo
// draws into them without a copy.

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace mpdm::viz {

// An 8-bit straight (not premultiplied) sRGB colour; a = 255 is opaque.
struct Color {
  std::uint8_t r = 0, g = 0, b = 0, a = 255;
  friend bool operator==(const Color&, const Color&) = default;
};

inline constexpr Color kWhite{255, 255, 255, 255};
inline constexpr Color kBlack{0, 0, 0, 255};

// The fixed categorical palette of plots (matplotlib's "tab10"), indexed modulo its size.
Color PaletteColor(int index);
// One colour per behaviour, index 0 LK, 1 LCL, 2 LCR, shared by plots and bird's-eye frames so
// that a figure and an animation read the same way. Precondition: 0 <= index < 3.
Color BehaviorColor(int index);

class Image {
 public:
  // Preconditions (std::invalid_argument): 1 <= width, height <= 16384.
  Image(int width, int height, Color fill = kWhite);

  int width() const { return width_; }
  int height() const { return height_; }
  // Throws std::out_of_range naming the pixel unless 0 <= x < width and 0 <= y < height
  // (x to the right, y down from the top-left corner).
  Color At(int x, int y) const;
  void Set(int x, int y, Color c);

  // Writes a PNG with alpha; throws mpdm::FileError naming the path when it cannot be written.
  void SavePng(const std::string& path) const;
  // Reads any PNG cairo reads; throws mpdm::FileError naming the path otherwise.
  static Image ReadPng(const std::string& path);

  // The raw pixels for renderers: row-major, stride width() * 4 bytes, each a native-endian
  // 0xAARRGGBB word with the colour premultiplied by alpha (cairo's CAIRO_FORMAT_ARGB32).
  std::span<std::uint32_t> argb32() { return pixels_; }
  std::span<const std::uint32_t> argb32() const { return pixels_; }

 private:
  void CheckPixel(int x, int y) const;

  int width_, height_;
  std::vector<std::uint32_t> pixels_;
};

}  // namespace mpdm::viz
