// This library's VBIN and VLSTM against the same networks in libtorch (torch_behavior_net.h),
// with the bundled weights, in one sitting: the forward pass for N_a = 1, 8, 32 and 128 targets
// (the synthetic scenes of synthetic_batch.h, ~3 N_a vehicle rows) and a training step (forward,
// backward, gradient clipping, Adam) on a batch of 128, each with 1 and 2 threads. The two sides
// of every comparison run back to back, and the table at the end gives both times and the ratio
// libtorch / this library (above 1: this library is faster).
//
// Threads: libtorch's intra-op threads (torch::set_num_threads, which its BLAS follows when it is
// OpenBLAS-openmp). This library's forward pass always runs on one (it has no intra-op threads);
// its training step on TrainOptions::threads replicas (TrainingStep).
//
// Build: only when libtorch-dev is installed. Run: build/bench/torch_peer_benchmark (accepts
// Google Benchmark's flags, e.g. --benchmark_filter=forward/vbin).

#include <benchmark/benchmark.h>

#include <dlfcn.h>
#include <malloc.h>

#include <algorithm>
#include <cstdio>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "forward_benchmark.h"
#include "mpdm/common/error.h"
#include "mpdm/prediction/models.h"
#include "mpdm/prediction/training.h"
#include "synthetic_batch.h"
#include "torch_behavior_net.h"

namespace mpdm::torch_peer {
namespace {

constexpr int kTrainBatch = 128;

std::unique_ptr<BehaviorNet<float>> Bundled(const std::string& kind) {
  return LoadBehaviorNet(std::string(MPDM_MODELS_DIR) + "/" + kind + ".safetensors");
}

void SetThreads(int threads) {
  Eigen::setNbThreads(1);
  torch::set_num_threads(threads);
}

// This library's forward pass has no intra-op threads: it runs on one in every case.
void ForwardMpdm(benchmark::State& state, const std::string& kind, int targets) {
  SetThreads(1);
  const auto net = Bundled(kind);
  TimeForward(state, *net, SyntheticBehaviorBatch(targets, 2));
}

void ForwardTorch(benchmark::State& state, const std::string& kind, int targets, int threads) {
  SetThreads(threads);
  const auto net = Bundled(kind);
  TorchBehaviorNet peer(*net);
  peer.eval();
  const TorchBatch batch = ToTorch(SyntheticBehaviorBatch(targets, 2), net->config());
  torch::InferenceMode inference;
  peer.Forward(batch);
  for (auto _ : state) {
    torch::Tensor logits = peer.Forward(batch);
    benchmark::DoNotOptimize(logits.data_ptr<float>());
    benchmark::ClobberMemory();
  }
  CountPerTarget(state, targets);
}

void TrainMpdm(benchmark::State& state, const std::string& kind, int threads) {
  SetThreads(1);
  const auto net = Bundled(kind);
  net->set_training(true);
  TrainingStep step(*net, nn::AdamOptions{}, threads, TrainOptions{}.clip_norm);
  const BehaviorBatch batch = SyntheticBehaviorBatch(kTrainBatch, 3);
  step.Run(batch);
  for (auto _ : state) benchmark::DoNotOptimize(step.Run(batch));
  CountPerTarget(state, kTrainBatch);
}

void TrainTorch(benchmark::State& state, const std::string& kind, int threads) {
  SetThreads(threads);
  const auto net = Bundled(kind);
  TorchBehaviorNet peer(*net);
  peer.train();
  torch::optim::Adam adam(peer.parameters(), torch::optim::AdamOptions(1e-3));
  const TorchBatch batch = ToTorch(SyntheticBehaviorBatch(kTrainBatch, 3), net->config());
  const double clip_norm = TrainOptions{}.clip_norm;
  const auto run = [&] {
    adam.zero_grad();
    torch::Tensor loss = torch::nn::functional::cross_entropy(peer.Forward(batch), batch.labels);
    loss.backward();
    torch::nn::utils::clip_grad_norm_(peer.parameters(), clip_norm);
    adam.step();
    return loss.item<float>();
  };
  run();
  for (auto _ : state) benchmark::DoNotOptimize(run());
  CountPerTarget(state, kTrainBatch);
}

// The BLAS libtorch calls: OpenBLAS names its kernels' core (Debian's 0.3.21 takes Zen 5 for a
// Haswell, AVX2, unless OPENBLAS_CORETYPE says otherwise); anything else is reported as found.
std::string BlasName() {
  using Config = char* (*)();
  if (const auto config = reinterpret_cast<Config>(dlsym(RTLD_DEFAULT, "openblas_get_config"))) {
    return config();
  }
  Dl_info info;
  const void* sgemm = dlsym(RTLD_DEFAULT, "sgemm_");
  if (sgemm != nullptr && dladdr(sgemm, &info) != 0 && info.dli_fname != nullptr) {
    return info.dli_fname;
  }
  return "unknown";
}

// The console output plus a table of each mpdm / torch pair at the end.
class PairReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    ConsoleReporter::ReportRuns(runs);
    for (const Run& run : runs) {
      if (run.run_type != Run::RT_Iteration || run.error_occurred) continue;
      std::string name = run.benchmark_name();
      const std::size_t slash = name.rfind('/');
      const std::string side = name.substr(slash + 1);
      name.resize(slash);
      // GetTimeUnitMultiplier(u): units u per second.
      const double us = run.GetAdjustedRealTime() /
                        benchmark::GetTimeUnitMultiplier(run.time_unit) *
                        benchmark::GetTimeUnitMultiplier(benchmark::kMicrosecond);
      (side == "mpdm" ? times_[name].first : times_[name].second) = us;
      if (std::find(order_.begin(), order_.end(), name) == order_.end()) order_.push_back(name);
    }
  }
  void Finalize() override {
    ConsoleReporter::Finalize();
    std::printf("\nlibtorch %s, BLAS %s\n", TORCH_VERSION, BlasName().c_str());
    std::printf("%-30s %12s %14s %8s\n", "case", "mpdm (us)", "libtorch (us)", "ratio");
    const auto cell = [](double us) { return us > 0 ? FormatFixed(us, 1) : std::string("-"); };
    for (const std::string& name : order_) {
      const auto [ours, theirs] = times_[name];
      const std::string ratio = ours > 0 && theirs > 0 ? FormatFixed(theirs / ours, 2) + "x" : "-";
      std::printf("%-30s %12s %14s %8s\n", name.c_str(), cell(ours).c_str(), cell(theirs).c_str(),
                  ratio.c_str());
    }
  }

 private:
  std::vector<std::string> order_;
  std::map<std::string, std::pair<double, double>> times_;
};

void Register() {
  for (const std::string kind : {"vbin", "vlstm"}) {
    for (int threads : {1, 2}) {
      for (int targets : {1, 8, 32, 128}) {
        const std::string name = "forward/" + kind + "/" + std::to_string(targets) +
                                 "/threads:" + std::to_string(threads);
        benchmark::RegisterBenchmark((name + "/mpdm").c_str(), ForwardMpdm, kind, targets)
            ->Unit(benchmark::kMicrosecond);
        benchmark::RegisterBenchmark((name + "/torch").c_str(), ForwardTorch, kind, targets,
                                     threads)
            ->Unit(benchmark::kMicrosecond);
      }
    }
  }
  for (const std::string kind : {"vbin", "vlstm"}) {
    for (int threads : {1, 2}) {
      const std::string name = "train_step/" + kind + "/" + std::to_string(kTrainBatch) +
                               "/threads:" + std::to_string(threads);
      benchmark::RegisterBenchmark((name + "/mpdm").c_str(), TrainMpdm, kind, threads)
          ->Unit(benchmark::kMicrosecond);
      benchmark::RegisterBenchmark((name + "/torch").c_str(), TrainTorch, kind, threads)
          ->Unit(benchmark::kMicrosecond);
    }
  }
}

}  // namespace
}  // namespace mpdm::torch_peer

int main(int argc, char** argv) {
  // libtorch allocates every intermediate tensor afresh; glibc's default returns the large ones to
  // the system after each call, and the page faults of getting them back made its 128-target
  // forward pass vary from 6 to 19 ms between runs. Keeping freed memory (what the jemalloc or
  // tcmalloc of PyTorch's CPU tuning guide do) gives libtorch its best, stable times. This
  // library allocates nothing per call, so the setting does not touch its side.
  mallopt(M_MMAP_THRESHOLD, 1 << 30);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  mpdm::torch_peer::Register();
  mpdm::torch_peer::PairReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();
  return 0;
}
