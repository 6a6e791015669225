// Reading the five shared highD recordings (tracks gzip-compressed, 816,791 rows at 5 Hz): inflate,
// parse, both directions' road frames and the 10 Hz resampling, as every command that takes a
// recording does it (mpdm::LoadRecordings). Target: all five in < 5 s. The data directory is
// $MPDM_DATA_DIR (default ../shared/data); the benchmark says so and stops when it is absent.
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include "mpdm/common/highd.h"
#include "mpdm/common/recording.h"

namespace mpdm {
namespace {

std::vector<std::string> SharedRecordings() {
  const char* env = std::getenv("MPDM_DATA_DIR");
  const std::filesystem::path dir =
      std::filesystem::path(env != nullptr && *env != 0 ? env : "../shared/data") / "highd";
  std::vector<std::string> out;
  for (const char* id : {"01", "06", "26", "30", "36"}) {
    const auto p = dir / (std::string(id) + "_tracks.csv.gz");
    if (std::filesystem::exists(p)) out.push_back(p.string());
  }
  return out;
}

void BM_LoadHighDAll(benchmark::State& state) {
  const std::vector<std::string> files = SharedRecordings();
  if (files.size() != 5) {
    state.SkipWithError("the five highD recordings are not in $MPDM_DATA_DIR/highd");
    return;
  }
  std::size_t rows = 0, points = 0;
  for (auto _ : state) {
    rows = points = 0;
    for (const std::string& f : files) {
      for (const Recording& r : LoadRecordings(f)) {
        rows += r.rows;
        for (const Track& t : r.tracks) points += t.points.size();
      }
    }
    benchmark::DoNotOptimize(points);
  }
  state.counters["rows"] = static_cast<double>(rows);
  state.counters["points_10hz"] = static_cast<double>(points);
  state.counters["rows/s"] =
      benchmark::Counter(static_cast<double>(rows), benchmark::Counter::kIsIterationInvariantRate);
}

// The road frames and 10 Hz resampling alone (no file I/O), on the largest file (recording 26).
void BM_BuildHighDRecordings26(benchmark::State& state) {
  const std::vector<std::string> files = SharedRecordings();
  if (files.size() != 5) {
    state.SkipWithError("the five highD recordings are not in $MPDM_DATA_DIR/highd");
    return;
  }
  const HighDTable table = ReadHighD(files[2]);
  std::size_t rows = 0;
  for (auto _ : state) {
    rows = BuildHighDRecordings(table).front().rows;
    benchmark::DoNotOptimize(rows);
  }
  state.counters["rows"] = static_cast<double>(table.rows.size());
}

BENCHMARK(BM_LoadHighDAll)->Unit(benchmark::kMillisecond)->MinTime(3.0);
BENCHMARK(BM_BuildHighDRecordings26)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace mpdm

BENCHMARK_MAIN();
