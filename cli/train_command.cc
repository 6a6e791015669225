// `mpdm train` and `mpdm eval`: behaviour models on recordings, per the evaluation protocol.
#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <set>
#include <stdexcept>
#include <string_view>
#include <utility>

#include <nlohmann/json.hpp>

#include "behavior_plots.h"
#include "command.h"
#include "mpdm/common/error.h"
#include "mpdm/prediction/safetensors.h"
#include "mpdm/prediction/training.h"
#include "progress.h"

namespace mpdm::cli {
namespace {

std::string Join(const std::vector<std::string>& v) {
  std::string out;
  for (const std::string& s : v) out += (out.empty() ? "" : " ") + s;
  return out;
}

int RunTrain(const ParsedArgs& args) {
  TrainOptions options;
  options.kind = args.Get("--model");
  options.max_epochs = static_cast<int>(args.GetInt("--epochs"));
  options.batch_size = static_cast<int>(args.GetInt("--batch-size"));
  options.learning_rate = args.GetDouble("--lr");
  options.seed = static_cast<std::uint64_t>(args.GetInt("--seed"));
  options.threads = static_cast<int>(args.GetInt("--threads"));
  options.sample_stride = static_cast<int>(args.GetInt("--stride"));
  options.patience = static_cast<int>(args.GetInt("--patience"));
  options.class_weights = args.Has("--class-weights");
  options.normalize = !args.Has("--no-normalization");
  try {
    options.virtual_neighbors = ParseVirtualNeighbors(args.Get("--virtual-neighbors"));
  } catch (const std::invalid_argument&) {
    throw UsageError("option --virtual-neighbors: '" + args.Get("--virtual-neighbors") +
                     "' is not shifted_target or mean");
  }
  options.config.niu_output_relu = !args.Has("--no-niu-relu");
  if (!options.config.niu_output_relu && options.kind != "vbin") {
    throw UsageError("--no-niu-relu is for --model vbin (the NIU is VBIN's)");
  }
  options.checkpoint = args.Has("--checkpoint") ? args.Get("--checkpoint") : "";
  options.init_model = args.Has("--init") ? args.Get("--init") : "";
  options.weight_decay = args.GetDouble("--weight-decay");
  if (!(options.weight_decay >= 0)) throw UsageError("--weight-decay: must be non-negative");
  const std::string out = args.Get("--out");
  options.curves_csv = args.Has("--curves") ? args.Get("--curves") : out + ".curves.csv";
  const std::vector<std::string> data = args.GetAll("--data");
  if (data.empty()) throw UsageError("missing --data RECORDING");

  const DatasetOptions dataset_options;
  const BehaviorDataset ds = LoadDataset(data, dataset_options, args.Get("--cache"), stderr);
  std::unique_ptr<Progress> bar;
  int shown_epoch = 0;
  const TrainResult r = TrainBehaviorModel(
      ds, options, [&](int epoch, int step, int steps, double loss, double rate) {
        if (epoch != shown_epoch) {
          if (bar) bar->Finish();
          bar = std::make_unique<Progress>("epoch " + std::to_string(epoch), steps, "steps");
          shown_epoch = epoch;
        }
        char note[96];
        std::snprintf(note, sizeof note, "loss %.4f, %.0f samples/s", loss, rate);
        bar->Update(step, note);
      });
  if (bar) bar->Finish();
  for (const EpochStats& e : r.curve) {
    std::fprintf(stderr, "epoch %2d  train loss %.4f  validation NLL %.4f  %.0f samples/s\n",
                 e.epoch, e.train_loss, e.validation_nll, e.samples_per_second);
  }
  std::map<std::string, std::string> meta;
  meta["training_data"] = Sha256Hex(DatasetCacheKey(data, dataset_options));
  meta["training_files"] = Join(data);
  const TrainingDataProvenance provenance = DescribeTrainingData(ds);
  meta["trained_on"] = provenance.trained_on;
  meta["terms"] = provenance.terms;
  if (!options.init_model.empty()) meta["init_model"] = options.init_model;
  // What reproduces this file: every option that shaped it.
  std::string command = "mpdm train --model " + options.kind + " --data " + Join(data);
  command += " --epochs " + std::to_string(options.max_epochs);
  command += " --batch-size " + std::to_string(options.batch_size);
  command += " --lr " + args.Get("--lr") + " --seed " + std::to_string(options.seed);
  command += " --stride " + std::to_string(options.sample_stride);
  if (options.class_weights) command += " --class-weights";
  if (!options.normalize) command += " --no-normalization";
  if (options.virtual_neighbors != VirtualNeighbors::kShiftedTarget) {
    command += std::string(" --virtual-neighbors ") + ToString(options.virtual_neighbors);
  }
  if (!options.config.niu_output_relu) command += " --no-niu-relu";
  if (!options.init_model.empty()) command += " --init " + options.init_model;
  if (options.weight_decay > 0) command += " --weight-decay " + args.Get("--weight-decay");
  meta["command"] = command + " --out " + out;
  meta["best_epoch"] = std::to_string(r.best_epoch);
  meta["train_samples"] = std::to_string(r.train_samples);
  SaveBehaviorModel(out, r.model, meta);
  std::fprintf(stderr,
               "wrote %s: %s, best epoch %d (validation NLL %.4f), temperature %.3f, %.0f s\n",
               out.c_str(), options.kind.c_str(), r.best_epoch, r.best_validation_nll,
               r.model.temperature, r.wall_seconds);
  return 0;
}

nlohmann::json ScoresJson(const ClassScores& c) {
  return {
      {"precision", c.precision},    {"recall", c.recall}, {"f1", c.f1}, {"tp", c.tp}, {"fp", c.fp},
      {"critical_fn", c.critical_fn}};
}

nlohmann::json MetricsJson(const BehaviorMetrics& m, double seconds_per_sample) {
  nlohmann::json bins = nlohmann::json::array();
  for (int b = 0; b < kTtlcBins; ++b) {
    const double v = m.nll_by_ttlc[static_cast<std::size_t>(b)];
    bins.push_back({{"ttlc_from_s", 0.5 * b},
                    {"ttlc_to_s", 0.5 * (b + 1)},
                    {"samples", m.count_by_ttlc[static_cast<std::size_t>(b)]},
                    {"nll", std::isnan(v) ? nlohmann::json() : nlohmann::json(v)}});
  }
  nlohmann::json reliability = nlohmann::json::array();
  for (const auto& r : m.reliability) {
    reliability.push_back(
        {{"confidence", r.confidence}, {"accuracy", r.accuracy}, {"count", r.count}});
  }
  return {{"samples", m.samples},
          {"lc_events", m.lc_events},
          {"lk_events", m.lk_events},
          {"micro", ScoresJson(m.micro)},
          {"lcl", ScoresJson(m.per_class[0])},
          {"lcr", ScoresJson(m.per_class[1])},
          {"critical_fn", m.critical_fn},
          {"critical_fp", m.critical_fp},
          {"nll", m.nll},
          {"nll_lk_events",
           std::isnan(m.nll_lk_events) ? nlohmann::json() : nlohmann::json(m.nll_lk_events)},
          {"nll_by_ttlc", bins},
          {"average_prediction_time_s", m.average_prediction_time},
          {"ece", m.ece},
          {"reliability", reliability},
          {"seconds_per_sample", seconds_per_sample}};
}

// The paper's Tables III and IV (Ding, Chen & Shen 2019, NGSIM, 13,338 predictions), per kind.
struct PaperRow {
  std::string_view kind;
  double precision, recall, f1, prediction_time;
  long critical_fn, critical_fp;
};
constexpr std::array<PaperRow, 5> kPaperRows = {{
    {"vlstm", 0.802, 0.920, 0.857, 1.999, 435, 564},
    {"slstm", 0.890, 0.900, 0.895, 2.355, 597, 349},
    {"clstm", 0.885, 0.932, 0.908, 2.294, 400, 387},
    {"simp", 0.873, 0.931, 0.901, 2.102, 477, 562},
    {"vbin", 0.922, 0.967, 0.944, 2.622, 206, 322},
}};

std::string Upper(std::string s) {
  for (char& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

std::string Format(const char* format, auto... values) {
  char buffer[256];
  std::snprintf(buffer, sizeof buffer, format, values...);
  return buffer;
}

// A model file as `mpdm eval` scores it: with --no-temperature the network's raw softmax.
BehaviorModel LoadEvalModel(const ParsedArgs& args, const std::string& path) {
  BehaviorModel model = LoadBehaviorModel(path);
  if (args.Has("--no-temperature")) model.temperature = 1.0;
  return model;
}

// Names for figures and the NLL table: the kind, and the file's stem where a kind recurs (an
// ablation next to its reference).
std::vector<std::string> ModelLabels(const std::vector<BehaviorModel>& models,
                                     const std::vector<std::string>& files) {
  std::vector<std::string> labels;
  for (std::size_t i = 0; i < models.size(); ++i) {
    const std::string kind = models[i].net->kind();
    const auto same = std::count_if(models.begin(), models.end(),
                                    [&](const BehaviorModel& m) { return m.net->kind() == kind; });
    labels.push_back(Upper(kind) +
                     (same > 1 ? " " + std::filesystem::path(files[i]).stem().string() : ""));
  }
  return labels;
}

// The dataset of the --data recordings for the --split of `mpdm eval`.
BehaviorDataset LoadEvalDataset(const ParsedArgs& args, std::string* split) {
  *split = args.Get("--split");
  if (*split != "test" && *split != "all") {
    throw UsageError("option --split: '" + *split + "' is not test or all");
  }
  DatasetOptions options;
  options.whole_recording_split = *split == "all";
  const std::vector<std::string> data = args.GetAll("--data");
  if (data.empty()) throw UsageError("missing --data RECORDING");
  return LoadDataset(data, options, args.Get("--cache"), stderr);
}

// `mpdm eval --compare`: every model on the same samples, the paper's Tables III and IV.
int RunCompare(const ParsedArgs& args) {
  const std::vector<std::string>& files = args.positional();
  if (files.empty()) throw UsageError("--compare needs at least one MODEL file");
  if (args.Has("--model")) throw UsageError("give either --model FILE or --compare MODEL...");
  if (args.Has("--predictions-out")) throw UsageError("--predictions-out is for one --model");
  std::vector<BehaviorModel> models;
  for (const std::string& f : files) models.push_back(LoadEvalModel(args, f));
  const std::vector<std::string> labels = ModelLabels(models, files);
  std::string split;
  const BehaviorDataset ds = LoadEvalDataset(args, &split);
  const std::vector<std::size_t> samples = ds.SamplesOf(Split::kTest);
  const std::vector<std::string> data = args.GetAll("--data");

  std::vector<BehaviorMetrics> metrics;
  std::vector<double> seconds(models.size());
  nlohmann::json rows = nlohmann::json::array();
  for (std::size_t i = 0; i < models.size(); ++i) {
    std::fprintf(stderr, "scoring %s\n", files[i].c_str());
    metrics.push_back(ComputeMetrics(PredictSamples(models[i], ds, samples, &seconds[i])));
    nlohmann::json j = MetricsJson(metrics.back(), seconds[i]);
    j["model"] = files[i];
    j["kind"] = models[i].net->kind();
    j["temperature"] = models[i].temperature;
    j["parameters"] = models[i].net->parameters().NumScalars();
    rows.push_back(j);
  }
  const BehaviorMetrics& m0 = metrics.front();
  std::string md;
  md += Format("%ld predictions (%s samples of %zu recordings), %ld LC and %ld LK events.\n\n",
               m0.samples, split.c_str(), data.size(), m0.lc_events, m0.lk_events);
  if (args.Has("--no-temperature")) {
    md += "Raw softmax: the models' fitted temperatures are not applied (--no-temperature).\n\n";
  }
  md +=
      "Table III (precision, recall and F1 micro over LCL/LCR; average prediction time) and "
      "Table IV (critical FN at TTLC < 1.5 s, critical FP at TTLC > 5.5 s), plus NLL, "
      "calibration and the network's time per prediction:\n\n";
  md +=
      "| method | precision | recall | F1 | avg. prediction time (s) | critical FN | critical FP "
      "| NLL | ECE | us/prediction |\n";
  md += "|---|---|---|---|---|---|---|---|---|---|\n";
  for (std::size_t i = 0; i < models.size(); ++i) {
    const BehaviorMetrics& m = metrics[i];
    md += Format("| %s (`%s`) | %.3f | %.3f | %.3f | %.3f | %ld | %ld | %.4f | %.4f | %.1f |\n",
                 Upper(models[i].net->kind()).c_str(), files[i].c_str(), m.micro.precision,
                 m.micro.recall, m.micro.f1, m.average_prediction_time, m.critical_fn,
                 m.critical_fp, m.nll, m.ece, 1e6 * seconds[i]);
  }
  for (const PaperRow& p : kPaperRows) {
    md += Format("| %s (paper, NGSIM) | %.3f | %.3f | %.3f | %.3f | %ld | %ld | | | |\n",
                 Upper(std::string(p.kind)).c_str(), p.precision, p.recall, p.f1, p.prediction_time,
                 p.critical_fn, p.critical_fp);
  }
  md += "\nNLL by TTLC (LC-event samples, 0.5 s bins, upper edges in s):\n\n| method |";
  for (int b = 0; b < kTtlcBins; ++b) md += Format(" %.1f |", 0.5 * (b + 1));
  md += "\n|---|";
  for (int b = 0; b < kTtlcBins; ++b) md += "---|";
  md += "\n";
  for (std::size_t i = 0; i < models.size(); ++i) {
    md += "| " + labels[i] + " |";
    for (double v : metrics[i].nll_by_ttlc) md += std::isnan(v) ? " |" : Format(" %.3f |", v);
    md += "\n";
  }
  if (args.Has("--out-md")) {
    const std::string path = args.Get("--out-md");
    std::ofstream out(path);
    out << md;
    if (!out) throw FileError(path, 0, "cannot write");
  }
  if (args.Has("--plots-out")) {
    std::vector<std::pair<std::string, BehaviorMetrics>> labelled;
    for (std::size_t i = 0; i < models.size(); ++i) labelled.emplace_back(labels[i], metrics[i]);
    for (const std::string& path : WriteComparisonPlots(labelled, args.Get("--plots-out")))
      std::fprintf(stderr, "wrote %s\n", path.c_str());
  }
  if (args.Has("--json")) {
    nlohmann::json paper = nlohmann::json::array();
    for (const PaperRow& p : kPaperRows) {
      paper.push_back({{"kind", p.kind},
                       {"precision", p.precision},
                       {"recall", p.recall},
                       {"f1", p.f1},
                       {"average_prediction_time_s", p.prediction_time},
                       {"critical_fn", p.critical_fn},
                       {"critical_fp", p.critical_fp}});
    }
    const nlohmann::json j = {{"data", data}, {"split", split}, {"models", rows}, {"paper", paper}};
    std::cout << j.dump(2) << "\n";
    return 0;
  }
  std::cout << md;
  return 0;
}

int RunEval(const ParsedArgs& args) {
  if (args.Has("--compare")) return RunCompare(args);
  if (!args.positional().empty()) {
    throw UsageError("unexpected argument '" + args.positional().front() +
                     "': MODEL files are for --compare");
  }
  if (args.Has("--out-md")) throw UsageError("--out-md is for --compare");
  const BehaviorModel model = LoadEvalModel(args, args.Get("--model"));
  std::string split;
  const BehaviorDataset ds = LoadEvalDataset(args, &split);
  const std::vector<std::string> data = args.GetAll("--data");
  double seconds = 0;
  const std::vector<PredictionRow> rows =
      PredictSamples(model, ds, ds.SamplesOf(Split::kTest), &seconds);
  if (args.Has("--predictions-out")) WritePredictionsCsv(rows, args.Get("--predictions-out"));
  const BehaviorMetrics m = ComputeMetrics(rows);
  if (args.Has("--plots-out")) {
    const std::string label = Upper(model.net->kind());
    for (const std::string& path : WriteBehaviorPlots(rows, label, args.Get("--plots-out")))
      std::fprintf(stderr, "wrote %s\n", path.c_str());
  }
  nlohmann::json j = MetricsJson(m, seconds);
  j["model"] = args.Get("--model");
  j["kind"] = model.net->kind();
  j["data"] = data;
  j["split"] = split;
  j["temperature"] = model.temperature;
  if (args.Has("--json")) {
    std::cout << j.dump(2) << "\n";
    return 0;
  }
  std::printf("%s (%s) on %s samples of %s: %ld predictions, %ld LC and %ld LK events\n\n",
              args.Get("--model").c_str(), model.net->kind().c_str(), split.c_str(),
              Join(data).c_str(), m.samples, m.lc_events, m.lk_events);
  std::printf(
      "| method | precision | recall | F1 | avg. prediction time (s) | critical FN | critical FP "
      "|\n");
  std::printf("|---|---|---|---|---|---|---|\n");
  std::printf("| %s | %.3f | %.3f | %.3f | %.3f | %ld | %ld |\n", model.net->kind().c_str(),
              m.micro.precision, m.micro.recall, m.micro.f1, m.average_prediction_time,
              m.critical_fn, m.critical_fp);
  std::printf("| paper VBIN | 0.922 | 0.967 | 0.944 | 2.622 | 206 | 322 |\n\n");
  for (int c = 0; c < 2; ++c) {
    const ClassScores& s = m.per_class[static_cast<std::size_t>(c)];
    std::printf("%s: precision %.3f recall %.3f F1 %.3f (TP %ld, FP %ld, critical FN %ld)\n",
                c == 0 ? "LCL" : "LCR", s.precision, s.recall, s.f1, s.tp, s.fp, s.critical_fn);
  }
  std::printf("NLL %.4f (LK events %.4f), ECE %.4f, %.1f us per prediction\n", m.nll,
              m.nll_lk_events, m.ece, 1e6 * seconds);
  std::printf("NLL by TTLC (s):");
  for (int b = 0; b < kTtlcBins; ++b)
    std::printf(" %.1f:%.3f", 0.5 * (b + 1), m.nll_by_ttlc[static_cast<std::size_t>(b)]);
  std::printf("\n");
  return 0;
}

}  // namespace

void RegisterTrainCommands(Registry& registry) {
  registry.Add(
      {.path = {"train"},
       .summary = "train a behaviour model (vbin, vlstm, slstm, clstm, simp) on recordings",
       .description =
           "Builds the behaviour dataset of the --data recordings (cached), trains on its\n"
           "training split with Adam and early stopping on the validation NLL, fits a\n"
           "softmax temperature on the validation split and writes a safetensors file\n"
           "with the normalisation, temperature, data digest and this command. Learning\n"
           "curves go to OUT.curves.csv. With --checkpoint, training resumes from it.",
       .options = {{.name = "--model",
                    .value_name = "KIND",
                    .help = "vbin, vlstm, slstm, clstm or simp",
                    .default_value = "vbin"},
                   {.name = "--data",
                    .value_name = "RECORDING",
                    .help = "NGSIM file or highD NN_tracks.csv[.gz]",
                    .repeatable = true},
                   {.name = "--out", .value_name = "FILE.safetensors", .help = "model file"},
                   {.name = "--epochs",
                    .value_name = "N",
                    .help = "maximum epochs",
                    .default_value = "20"},
                   {.name = "--batch-size",
                    .value_name = "N",
                    .help = "samples per step",
                    .default_value = "128"},
                   {.name = "--lr",
                    .value_name = "X",
                    .help = "Adam learning rate",
                    .default_value = "0.001"},
                   {.name = "--seed",
                    .value_name = "S",
                    .help = "initialisation and shuffling",
                    .default_value = "1"},
                   {.name = "--threads",
                    .value_name = "N",
                    .help = "1 or 2 replicas",
                    .default_value = "2"},
                   {.name = "--stride",
                    .value_name = "K",
                    .help = "every K-th frame of the training samples",
                    .default_value = "1"},
                   {.name = "--patience",
                    .value_name = "N",
                    .help = "early-stopping patience (epochs)",
                    .default_value = "4"},
                   {.name = "--class-weights",
                    .help = "weight the loss by inverse class frequency (ablation)"},
                   {.name = "--no-normalization",
                    .help = "raw features, no training-set mean and std (ablation)"},
                   {.name = "--virtual-neighbors",
                    .value_name = "RULE",
                    .help = "empty neighbour slots: shifted_target (protocol) or mean "
                            "(ablation)",
                    .default_value = "shifted_target"},
                   {.name = "--no-niu-relu",
                    .help = "vbin: no ReLU after the NIU's last layer (ablation)"},
                   {.name = "--weight-decay",
                    .value_name = "X",
                    .help = "AdamW decoupled weight decay",
                    .default_value = "0"},
                   {.name = "--init",
                    .value_name = "FILE.safetensors",
                    .help = "fine-tune: start from this model's weights and normalisation"},
                   {.name = "--checkpoint",
                    .value_name = "FILE",
                    .help = "checkpoint to write and resume from"},
                   {.name = "--curves",
                    .value_name = "FILE.csv",
                    .help = "learning curves (default OUT.curves.csv)"},
                   {.name = "--cache",
                    .value_name = "DIR",
                    .help = "dataset cache",
                    .default_value = "out/cache"}},
       .run = RunTrain});
  registry.Add(
      {.path = {"eval"},
       .summary = "score a behaviour model with the protocol's metrics",
       .description =
           "Precision, recall and F1 (micro over LCL/LCR and per class), critical FN/FP,\n"
           "NLL overall and per TTLC bin, average prediction time and calibration (ECE)\n"
           "on the test split of the --data recordings, or on all their samples with\n"
           "--split all (for recordings held out whole). With --compare, every MODEL on\n"
           "the same samples side by side: the paper's Tables III and IV and the NLL,\n"
           "next to the paper's numbers.",
       .positional_name = "MODEL...",
       .min_positional = 0,
       .max_positional = -1,
       .options = {{.name = "--model", .value_name = "FILE", .help = "model file"},
                   {.name = "--compare", .help = "compare the MODEL files given as arguments"},
                   {.name = "--data",
                    .value_name = "RECORDING",
                    .help = "NGSIM file or highD NN_tracks.csv[.gz]",
                    .repeatable = true},
                   {.name = "--split",
                    .value_name = "test|all",
                    .help = "which samples",
                    .default_value = "test"},
                   {.name = "--no-temperature",
                    .help = "score the raw softmax, without the fitted temperature (ablation)"},
                   {.name = "--json", .help = "machine-readable output"},
                   {.name = "--predictions-out",
                    .value_name = "FILE.csv",
                    .help = "per-sample predictions"},
                   {.name = "--out-md",
                    .value_name = "FILE.md",
                    .help = "--compare: the tables as Markdown"},
                   {.name = "--plots-out",
                    .value_name = "DIR",
                    .help = "PNG figures (NLL and prediction distribution vs TTLC, "
                            "reliability; with --compare all models)"},
                   {.name = "--cache",
                    .value_name = "DIR",
                    .help = "dataset cache",
                    .default_value = "out/cache"}},
       .run = RunEval});
}

}  // namespace mpdm::cli
