// One bird's-eye frame of a busy 5-lane highway (1200 x 300 px, 40 vehicles with behaviour
// arrows, plan and alternatives): rendering, GIF encoding, and both.
#include <benchmark/benchmark.h>

#include <cmath>
#include <filesystem>

#include "mpdm/viz/gif_writer.h"
#include "mpdm/viz/scene_frame.h"

namespace mpdm::viz {
namespace {

constexpr double kLane = 3.7;
constexpr int kLanes = 5;

SceneFrame BusyFrame() {
  SceneFrame f;
  for (int i = 0; i <= kLanes; ++i) {
    LaneLine line{.style = i == 0 || i == kLanes ? LineStyle::kSolid : LineStyle::kDashed};
    for (double x = -200; x <= 400; x += 20) line.points.push_back({x, i * kLane});
    f.lane_lines.push_back(std::move(line));
  }
  for (int k = 0; k < 40; ++k) {
    const int lane = k % kLanes;
    f.vehicles.push_back(
        {.x = -90 + 4.6 * k + 7 * lane,
         .y = (lane + 0.5) * kLane,
         .heading = 0.02 * std::sin(k),
         .role = k == 20 ? VehicleRole::kEgo : VehicleRole::kOther,
         .label = std::to_string(1000 + k),
         .behavior = std::array<double, 3>{0.7, 0.2, 0.1},
         .ground_truth = k % 13 == 0 ? std::optional<std::string>("LC now") : std::nullopt});
  }
  for (double x = 0; x <= 80; x += 2) f.ego_plan.push_back({x, 2.5 * kLane + 0.02 * x});
  for (int a = 0; a < 4; ++a) {
    std::vector<Eigen::Vector2d> alt;
    for (double x = 0; x <= 80; x += 2) alt.push_back({x, 2.5 * kLane + (a - 1.5) * 0.05 * x});
    f.alternatives.push_back(std::move(alt));
  }
  f.info = {"t = 12.3 s", "decision: LCL", "speed 24.1 m/s"};
  return f;
}

const ViewOptions kView{.center = {0, 2.5 * kLane}};

void BM_RenderFrame(benchmark::State& state) {
  const SceneFrame f = BusyFrame();
  for (auto _ : state) benchmark::DoNotOptimize(RenderSceneFrame(f, kView));
}
BENCHMARK(BM_RenderFrame)->Unit(benchmark::kMillisecond);

void BM_EncodeGifFrame(benchmark::State& state) {
  const Image im = RenderSceneFrame(BusyFrame(), kView);
  const std::string path = (std::filesystem::temp_directory_path() / "render_bench.gif").string();
  GifWriter w(path, im.width(), im.height(), 10);
  for (auto _ : state) w.AddFrame(im);
  w.Close();
  std::filesystem::remove(path);
}
BENCHMARK(BM_EncodeGifFrame)->Unit(benchmark::kMillisecond);

void BM_RenderAndEncode(benchmark::State& state) {
  const SceneFrame f = BusyFrame();
  const std::string path = (std::filesystem::temp_directory_path() / "render_bench2.gif").string();
  GifWriter w(path, kView.width_px, kView.height_px, 10);
  for (auto _ : state) w.AddFrame(RenderSceneFrame(f, kView));
  w.Close();
  std::filesystem::remove(path);
}
BENCHMARK(BM_RenderAndEncode)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace mpdm::viz

BENCHMARK_MAIN();
