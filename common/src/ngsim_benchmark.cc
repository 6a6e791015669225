// Throughput of the NGSIM reader and writer on a synthetic full period: 1,500 vehicles x 800
// frames = 1.2 million rows of the portal CSV (~150 MB), about the size of one 15-minute
// US-101 or I-80 file. The values follow NGSIM's conventions (feet, 3 decimals, 10 Hz).

#include <benchmark/benchmark.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <ostream>
#include <sstream>
#include <streambuf>
#include <string>
#include <vector>

#include "mpdm/common/ngsim.h"
#include "mpdm/common/recording.h"

namespace mpdm {
namespace {

constexpr int kVehicles = 1500;
constexpr int kFramesPerVehicle = 800;

// A small deterministic generator (the standard distributions differ between libraries).
class Random {
 public:
  explicit Random(std::uint64_t seed) : state_(seed) {}
  double Uniform() {  // [0, 1)
    state_ = state_ * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<double>(state_ >> 11) * 0x1.0p-53;
  }

 private:
  std::uint64_t state_;
};

double Round3(double v) { return std::round(v * 1000.0) / 1000.0; }

NgsimTable SyntheticTable() {
  NgsimTable t;
  t.source = "synthetic";
  t.locations = {"us-101"};
  t.present.fill(true);
  t.rows.reserve(static_cast<std::size_t>(kVehicles) * kFramesPerVehicle);
  Random random(20050615);
  for (int v = 1; v <= kVehicles; ++v) {
    const int lane = 1 + static_cast<int>(random.Uniform() * 5);
    const int first_frame = 10 + v * 6;
    const double length = Round3(13.0 + random.Uniform() * 10.0);
    const double width = Round3(5.0 + random.Uniform() * 3.5);
    const int vehicle_class = random.Uniform() < 0.05 ? 3 : 2;
    double y = random.Uniform() * 40.0;
    double speed = 20.0 + random.Uniform() * 40.0;
    for (int f = 0; f < kFramesPerVehicle; ++f) {
      NgsimRow r;
      r.vehicle_id = v;
      r.frame_id = first_frame + f;
      r.total_frames = kFramesPerVehicle;
      r.global_time_ms = 1118846978900 + 100LL * r.frame_id;
      const double accel = (random.Uniform() - 0.5) * 6.0;
      speed = std::clamp(speed + accel * 0.1, 0.0, 80.0);
      y += speed * 0.1;
      r.local_x = Round3(12.0 * lane - 6.0 + (random.Uniform() - 0.5) * 3.0);
      r.local_y = Round3(y);
      r.global_x = Round3(6451137.641 + 0.3 * y + r.local_x);
      r.global_y = Round3(1873344.962 + 0.95 * y);
      r.length = length;
      r.width = width;
      r.vehicle_class = vehicle_class;
      r.velocity = Round3(speed);
      r.acceleration = Round3(accel);
      r.lane_id = lane;
      r.preceding = v > 5 ? v - 5 : 0;
      r.following = v + 5 <= kVehicles ? v + 5 : 0;
      r.space_headway = r.preceding != 0 ? Round3(40.0 + random.Uniform() * 200.0) : 0.0;
      r.time_headway = r.preceding != 0
                           ? std::round(r.space_headway / std::max(speed, 1.0) * 100.0) / 100.0
                           : 9999.99;
      t.rows.push_back(r);
    }
  }
  return t;
}

const NgsimTable& Table() {
  static const NgsimTable table = SyntheticTable();
  return table;
}

// Rows in vehicle-then-frame order, as the original .txt files.
const std::string& PortalCsv() {
  static const std::string text = [] {
    std::ostringstream out;
    WriteNgsimCsv(Table(), out);
    return std::move(out).str();
  }();
  return text;
}

// The same rows in a deterministic shuffled order: the duplicate check cannot take its sorted
// fast path and sorts the keys.
const std::string& ShuffledPortalCsv() {
  static const std::string text = [] {
    const std::string& sorted = PortalCsv();
    std::vector<std::string_view> lines;
    std::size_t pos = sorted.find('\n') + 1;
    const std::string_view header(sorted.data(), pos);
    while (pos < sorted.size()) {
      const std::size_t nl = sorted.find('\n', pos);
      lines.emplace_back(sorted.data() + pos, nl + 1 - pos);
      pos = nl + 1;
    }
    Random random(42);
    for (std::size_t i = lines.size() - 1; i > 0; --i) {
      std::swap(lines[i], lines[static_cast<std::size_t>(random.Uniform() * (i + 1))]);
    }
    std::string out(header);
    out.reserve(sorted.size());
    for (std::string_view l : lines) out += l;
    return out;
  }();
  return text;
}

// The 18-column whitespace form of the same rows.
const std::string& Txt() {
  static const std::string text = [] {
    std::string out;
    out.reserve(PortalCsv().size());
    const std::string& csv = PortalCsv();
    std::size_t pos = csv.find('\n') + 1;
    while (pos < csv.size()) {
      const std::size_t nl = csv.find('\n', pos);
      std::size_t field = 0;
      for (std::size_t i = pos; i < nl && field < 18; ++i) {
        if (csv[i] == ',') {
          if (++field < 18) out += "  ";
        } else {
          out += csv[i];
        }
      }
      out += "\r\n";
      pos = nl + 1;
    }
    return out;
  }();
  return text;
}

// A temporary copy of the portal CSV on disk, removed at exit.
const std::string& CsvFile() {
  static const std::string path = [] {
    const char* tmp = std::getenv("TMPDIR");
    std::string p = std::string(tmp != nullptr ? tmp : "/tmp") + "/ngsim_benchmark_" +
                    std::to_string(::getpid()) + ".csv";
    WriteNgsimCsvFile(Table(), p);
    std::atexit([] { std::remove(CsvFile().c_str()); });
    return p;
  }();
  return path;
}

void ReportRows(benchmark::State& state, std::size_t bytes, std::size_t rows) {
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * bytes));
  state.counters["rows/s"] = benchmark::Counter(static_cast<double>(state.iterations() * rows),
                                                benchmark::Counter::kIsRate);
  state.counters["rows"] = static_cast<double>(rows);
}

void ParseBenchmark(benchmark::State& state, const std::string& text) {
  std::size_t rows = 0;
  for (auto _ : state) {
    NgsimTable t = ParseNgsim(text, "bench");
    rows = t.rows.size();
    benchmark::DoNotOptimize(t.rows.data());
  }
  ReportRows(state, text.size(), rows);
}

void BM_ParsePortalCsv(benchmark::State& state) { ParseBenchmark(state, PortalCsv()); }
void BM_ParsePortalCsvShuffled(benchmark::State& state) {
  ParseBenchmark(state, ShuffledPortalCsv());
}
void BM_ParseTxt(benchmark::State& state) { ParseBenchmark(state, Txt()); }

void BM_ReadNgsimFile(benchmark::State& state) {
  const std::string& path = CsvFile();
  std::size_t rows = 0;
  for (auto _ : state) {
    NgsimTable t = ReadNgsimFile(path);
    rows = t.rows.size();
    benchmark::DoNotOptimize(t.rows.data());
  }
  ReportRows(state, PortalCsv().size(), rows);
}

// The whole load a user waits for: parse, SI conversion, smoothing of every track, lane
// estimation and lane assignment (mpdm::LoadRecordings).
void BM_LoadRecordings(benchmark::State& state) {
  const std::string& path = CsvFile();
  std::size_t tracks = 0;
  for (auto _ : state) {
    std::vector<Recording> recs = LoadRecordings(path);
    tracks = recs.front().tracks.size();
    benchmark::DoNotOptimize(recs.data());
  }
  state.counters["tracks"] = static_cast<double>(tracks);
  ReportRows(state, PortalCsv().size(), Table().rows.size());
}

// Counts and discards what is written: the writer's own cost, without a growing string.
class CountingBuffer : public std::streambuf {
 public:
  std::size_t bytes() const { return bytes_; }

 protected:
  std::streamsize xsputn(const char*, std::streamsize n) override {
    bytes_ += static_cast<std::size_t>(n);
    return n;
  }
  int_type overflow(int_type c) override {
    ++bytes_;
    return c;
  }

 private:
  std::size_t bytes_ = 0;
};

void BM_WriteNgsimCsv(benchmark::State& state) {
  const NgsimTable& table = Table();  // generated before the timing
  std::size_t bytes = 0;
  for (auto _ : state) {
    CountingBuffer buffer;
    std::ostream out(&buffer);
    WriteNgsimCsv(table, out);
    bytes = buffer.bytes();
    benchmark::DoNotOptimize(bytes);
  }
  ReportRows(state, bytes, table.rows.size());
}

void BM_WriteNgsimCsvFile(benchmark::State& state) {
  const NgsimTable& table = Table();
  const std::string path = CsvFile() + ".out";
  for (auto _ : state) WriteNgsimCsvFile(table, path);
  std::remove(path.c_str());
  ReportRows(state, PortalCsv().size(), Table().rows.size());
}

BENCHMARK(BM_ParsePortalCsv)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_ParsePortalCsvShuffled)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_ParseTxt)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_ReadNgsimFile)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_LoadRecordings)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_WriteNgsimCsv)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_WriteNgsimCsvFile)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace mpdm

BENCHMARK_MAIN();
