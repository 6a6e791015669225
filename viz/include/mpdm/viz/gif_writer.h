#pragma once
// Animated GIF output (giflib) of Images, e.g. the bird's-eye frames of a closed-loop run.
// Colours are quantised to a fixed 256-colour palette (a 6 x 7 x 6 RGB cube plus 4 greys, no
// dithering): the frames are flat-shaded drawings, for which a fixed palette is exact enough
// (each channel within half a cube step: 26 for red and blue, 22 for green) and keeps every frame
// of a long run consistent. Translucent pixels are composited over white.

#include <cstdint>
#include <memory>
#include <string>

#include "mpdm/viz/image.h"

namespace mpdm::viz {

class GifWriter {
 public:
  // Opens `path` for a width x height animation showing each frame for delay_cs hundredths of a
  // second, looping forever. Throws mpdm::FileError naming the path when it cannot be created,
  // std::invalid_argument for sizes outside 1..16384 or delay_cs outside 0..65535.
  GifWriter(const std::string& path, int width, int height, int delay_cs);
  // Finishes the file when Close was not called; errors are then lost (call Close to see them).
  ~GifWriter();
  GifWriter(const GifWriter&) = delete;
  GifWriter& operator=(const GifWriter&) = delete;

  // Precondition (std::invalid_argument): the image has the animation's size; Close not called.
  // Throws mpdm::FileError on a write failure.
  void AddFrame(const Image& frame);
  // Writes the trailer and closes the file; throws mpdm::FileError on failure. Idempotent.
  void Close();
  int frames() const { return frames_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::string path_;
  int width_, height_, delay_cs_ = 0, frames_ = 0;
};

// The palette index of a colour and the palette itself (exposed for tests and for callers that
// want to pick colours that survive quantisation exactly).
std::uint8_t QuantizeToPalette(Color c);
Color GifPaletteColor(std::uint8_t index);

}  // namespace mpdm::viz
