#include "mpdm/viz/gif_writer.h"

#include <fcntl.h>
#include <gif_lib.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <vector>

#include "mpdm/common/error.h"

namespace mpdm::viz {
namespace {

// Palette layout: index r * 42 + g * 6 + b for the cube (r, b in 0..5, g in 0..6: the eye is
// most sensitive to green), then 4 greys between the cube's black and white.
constexpr int kRLevels = 6, kGLevels = 7, kBLevels = 6;
constexpr int kCube = kRLevels * kGLevels * kBLevels;  // 252
constexpr std::array<std::uint8_t, 4> kGreys = {51, 102, 153, 204};

std::uint8_t Level(int i, int levels) {
  return static_cast<std::uint8_t>(std::lround(i * 255.0 / (levels - 1)));
}

int Nearest(int v, int levels) { return static_cast<int>(std::lround(v * (levels - 1) / 255.0)); }

int Sq(int v) { return v * v; }

std::string GifErrorText(int code) {
  const char* s = GifErrorString(code);
  return s ? s : "giflib error " + std::to_string(code);
}

// Over white: the frame is opaque in the file.
Color Flatten(Color c) {
  if (c.a == 255) return c;
  const auto over = [&](std::uint8_t v) {
    return static_cast<std::uint8_t>((v * c.a + 255 * (255 - c.a) + 127) / 255);
  };
  return {over(c.r), over(c.g), over(c.b), 255};
}

}  // namespace

Color GifPaletteColor(std::uint8_t index) {
  if (index >= kCube) return {kGreys[index - kCube], kGreys[index - kCube], kGreys[index - kCube]};
  const int r = index / (kGLevels * kBLevels), g = (index / kBLevels) % kGLevels,
            b = index % kBLevels;
  return {Level(r, kRLevels), Level(g, kGLevels), Level(b, kBLevels)};
}

std::uint8_t QuantizeToPalette(Color c) {
  c = Flatten(c);
  const int r = Nearest(c.r, kRLevels), g = Nearest(c.g, kGLevels), b = Nearest(c.b, kBLevels);
  const auto cube = static_cast<std::uint8_t>(r * kGLevels * kBLevels + g * kBLevels + b);
  const Color q = GifPaletteColor(cube);
  int best_error = Sq(q.r - c.r) + Sq(q.g - c.g) + Sq(q.b - c.b);
  std::uint8_t best = cube;
  // The cube's greys are only black and white: the greys of road and text go to the 4 extra ones.
  for (std::size_t i = 0; i < kGreys.size(); ++i) {
    const int e = Sq(kGreys[i] - c.r) + Sq(kGreys[i] - c.g) + Sq(kGreys[i] - c.b);
    if (e < best_error) {
      best_error = e;
      best = static_cast<std::uint8_t>(kCube + static_cast<int>(i));
    }
  }
  return best;
}

struct GifWriter::Impl {
  GifFileType* gif = nullptr;
  std::vector<GifByteType> line;
};

GifWriter::GifWriter(const std::string& path, int width, int height, int delay_cs)
    : impl_(std::make_unique<Impl>()), path_(path), width_(width), height_(height) {
  MPDM_CHECK_ARGUMENT(width >= 1 && width <= 16384 && height >= 1 && height <= 16384, "GIF size",
                      "must be 1..16384 px each way");
  MPDM_CHECK_ARGUMENT(delay_cs >= 0 && delay_cs <= 65535, "GIF delay_cs", "must be 0..65535");
  int error = 0;
  // Opened here rather than by EGifOpenFileName, which creates files readable by the owner only.
  const int fd = open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0666);
  if (fd < 0) throw FileError(path, 0, std::string("cannot create GIF: ") + std::strerror(errno));
  impl_->gif = EGifOpenFileHandle(fd, &error);
  if (!impl_->gif) {
    close(fd);
    throw FileError(path, 0, "cannot create GIF: " + GifErrorText(error));
  }
  std::array<GifColorType, 256> colors{};
  for (int i = 0; i < 256; ++i) {
    const Color c = GifPaletteColor(static_cast<std::uint8_t>(i));
    colors[static_cast<std::size_t>(i)] = {c.r, c.g, c.b};
  }
  ColorMapObject* map = GifMakeMapObject(256, colors.data());
  const auto fail = [&](const char* what) {
    const int code = impl_->gif->Error;
    EGifCloseFile(impl_->gif, &error);
    impl_->gif = nullptr;
    throw FileError(path, 0, std::string(what) + ": " + GifErrorText(code));
  };
  EGifSetGifVersion(impl_->gif, true);  // GIF89a: needed for delays and looping
  const int ok = EGifPutScreenDesc(impl_->gif, width, height, 8, 0, map);
  GifFreeMapObject(map);
  if (ok != GIF_OK) fail("cannot write GIF header");
  // NETSCAPE2.0 application extension with loop count 0: loop forever.
  static const GifByteType kNetscape[] = "NETSCAPE2.0";
  static const GifByteType kLoop[] = {1, 0, 0};
  if (EGifPutExtensionLeader(impl_->gif, APPLICATION_EXT_FUNC_CODE) != GIF_OK ||
      EGifPutExtensionBlock(impl_->gif, 11, kNetscape) != GIF_OK ||
      EGifPutExtensionBlock(impl_->gif, 3, kLoop) != GIF_OK ||
      EGifPutExtensionTrailer(impl_->gif) != GIF_OK) {
    fail("cannot write GIF loop extension");
  }
  impl_->line.resize(static_cast<std::size_t>(width));
  delay_cs_ = delay_cs;
}

GifWriter::~GifWriter() {
  if (impl_ && impl_->gif) {
    int error = 0;
    EGifCloseFile(impl_->gif, &error);
  }
}

void GifWriter::AddFrame(const Image& frame) {
  MPDM_CHECK_ARGUMENT(impl_->gif != nullptr, "GIF frame", "writer of " + path_ + " is closed");
  MPDM_CHECK_ARGUMENT(frame.width() == width_ && frame.height() == height_, "GIF frame",
                      "is " + std::to_string(frame.width()) + " x " +
                          std::to_string(frame.height()) + ", the animation " +
                          std::to_string(width_) + " x " + std::to_string(height_));
  GraphicsControlBlock gcb{};
  gcb.DisposalMode = DISPOSE_DO_NOT;
  gcb.DelayTime = delay_cs_;
  gcb.TransparentColor = NO_TRANSPARENT_COLOR;
  GifByteType ext[4];
  EGifGCBToExtension(&gcb, ext);
  const auto check = [&](int ok) {
    if (ok != GIF_OK) {
      throw FileError(path_, 0,
                      "cannot write GIF frame " + std::to_string(frames_) + ": " +
                          GifErrorText(impl_->gif->Error));
    }
  };
  check(EGifPutExtension(impl_->gif, GRAPHICS_EXT_FUNC_CODE, 4, ext));
  check(EGifPutImageDesc(impl_->gif, 0, 0, width_, height_, false, nullptr));
  const std::span<const std::uint32_t> px = frame.argb32();
  // Memoise the last colour: drawings are runs of equal pixels, which makes this ~10x faster.
  std::uint32_t last = px.empty() ? 0 : ~px[0];
  GifByteType last_index = 0;
  for (int y = 0; y < height_; ++y) {
    for (int x = 0; x < width_; ++x) {
      const std::uint32_t p = px[static_cast<std::size_t>(y) * static_cast<std::size_t>(width_) +
                                 static_cast<std::size_t>(x)];
      if (p != last) {
        last = p;
        last_index = QuantizeToPalette(frame.At(x, y));
      }
      impl_->line[static_cast<std::size_t>(x)] = last_index;
    }
    check(EGifPutLine(impl_->gif, impl_->line.data(), width_));
  }
  ++frames_;
}

void GifWriter::Close() {
  if (!impl_->gif) return;
  int error = 0;
  const int ok = EGifCloseFile(impl_->gif, &error);
  impl_->gif = nullptr;
  if (ok != GIF_OK) throw FileError(path_, 0, "cannot finish GIF: " + GifErrorText(error));
}

}  // namespace mpdm::viz
