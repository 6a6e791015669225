#include "mpdm/viz/gif_writer.h"

#include <gif_lib.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdio>
#include <cstring>
#include <filesystem>

#include "mpdm/common/error.h"

namespace mpdm::viz {
namespace {

using ::testing::HasSubstr;

std::string TempPath(const char* name) {
  return (std::filesystem::temp_directory_path() / name).string();
}

// Half a cube step per channel (255 / 5 / 2 for red and blue, 255 / 6 / 2 for green).
void ExpectWithinPalette(Color got, Color want) {
  EXPECT_LE(std::abs(got.r - want.r), 26) << "red";
  EXPECT_LE(std::abs(got.g - want.g), 22) << "green";
  EXPECT_LE(std::abs(got.b - want.b), 26) << "blue";
}

TEST(GifWriter, WritesALoopingAnimationThatGiflibReadsBack) {
  const std::string path = TempPath("viz_gif_test.gif");
  const std::array<Color, 3> fills = {Color{250, 250, 250, 255}, Color{200, 30, 40, 255},
                                      Color{31, 119, 180, 255}};
  {
    GifWriter w(path, 40, 30, 7);
    for (const Color c : fills) {
      Image im(40, 30, c);
      im.Set(5, 6, Color{10, 200, 90, 255});
      w.AddFrame(im);
    }
    EXPECT_EQ(w.frames(), 3);
    w.Close();
  }
  int error = 0;
  GifFileType* gif = DGifOpenFileName(path.c_str(), &error);
  ASSERT_NE(gif, nullptr) << GifErrorString(error);
  ASSERT_EQ(DGifSlurp(gif), GIF_OK);
  EXPECT_EQ(gif->ImageCount, 3);
  EXPECT_EQ(gif->SWidth, 40);
  EXPECT_EQ(gif->SHeight, 30);
  const ColorMapObject* map = gif->SColorMap;
  ASSERT_NE(map, nullptr);
  for (int i = 0; i < gif->ImageCount; ++i) {
    const SavedImage& img = gif->SavedImages[i];
    const auto at = [&](int x, int y) {
      const GifColorType c = map->Colors[img.RasterBits[y * 40 + x]];
      return Color{c.Red, c.Green, c.Blue, 255};
    };
    ExpectWithinPalette(at(20, 20), fills[static_cast<std::size_t>(i)]);
    ExpectWithinPalette(at(5, 6), Color{10, 200, 90, 255});
    GraphicsControlBlock gcb;
    ASSERT_EQ(DGifSavedExtensionToGCB(gif, i, &gcb), GIF_OK);
    EXPECT_EQ(gcb.DelayTime, 7);
  }
  // The loop extension travels with the first image: NETSCAPE2.0, loop count 0 (forever).
  bool loops = false;
  const SavedImage& first = gif->SavedImages[0];
  for (int k = 0; k + 1 < first.ExtensionBlockCount; ++k) {
    const ExtensionBlock& b = first.ExtensionBlocks[k];
    if (b.Function == APPLICATION_EXT_FUNC_CODE && b.ByteCount == 11 &&
        std::memcmp(b.Bytes, "NETSCAPE2.0", 11) == 0) {
      const ExtensionBlock& data = first.ExtensionBlocks[k + 1];
      loops = data.ByteCount == 3 && data.Bytes[0] == 1 && data.Bytes[1] == 0 && data.Bytes[2] == 0;
    }
  }
  EXPECT_TRUE(loops);
  DGifCloseFile(gif, &error);
  std::remove(path.c_str());
}

TEST(GifWriter, RefusesBadPathsAndFrames) {
  try {
    GifWriter w("/nonexistent-dir/a.gif", 10, 10, 5);
    FAIL();
  } catch (const FileError& e) {
    EXPECT_THAT(e.what(), HasSubstr("/nonexistent-dir/a.gif"));
  }
  EXPECT_THROW(GifWriter(TempPath("viz_gif_bad.gif"), 0, 10, 5), std::invalid_argument);
  const std::string path = TempPath("viz_gif_size.gif");
  GifWriter w(path, 10, 10, 5);
  EXPECT_THROW(w.AddFrame(Image(11, 10)), std::invalid_argument);
  w.Close();
  EXPECT_THROW(w.AddFrame(Image(10, 10)), std::invalid_argument);
  std::remove(path.c_str());
}

TEST(GifPalette, PaletteColoursAreExactAndOthersWithinHalfAStep) {
  for (int i = 0; i < 256; ++i) {
    const Color c = GifPaletteColor(static_cast<std::uint8_t>(i));
    EXPECT_EQ(GifPaletteColor(QuantizeToPalette(c)), c) << "index " << i;
  }
  for (int v = 0; v < 256; v += 5) {
    for (const Color c : {Color{static_cast<std::uint8_t>(v), 17, 240, 255},
                          Color{99, static_cast<std::uint8_t>(v), 3, 255},
                          Color{static_cast<std::uint8_t>(v), static_cast<std::uint8_t>(v),
                                static_cast<std::uint8_t>(v), 255}}) {
      ExpectWithinPalette(GifPaletteColor(QuantizeToPalette(c)), c);
    }
  }
  // A translucent colour is taken over white: half-transparent black is mid grey.
  ExpectWithinPalette(GifPaletteColor(QuantizeToPalette(Color{0, 0, 0, 128})),
                      Color{127, 127, 127, 255});
}

}  // namespace
}  // namespace mpdm::viz
