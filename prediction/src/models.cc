// What all behaviour networks share: config, batch checks, the factory, replicas, sub-batches and
// model files. The networks themselves are in vbin.cc, vlstm.cc, slstm.cc, clstm.cc and simp.cc.

#include "mpdm/prediction/models.h"

#include <algorithm>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "mpdm/common/error.h"
#include "mpdm/prediction/safetensors.h"

namespace mpdm {

namespace {

constexpr char kKindKey[] = "mpdm.kind";
constexpr char kConfigKey[] = "mpdm.config";

// A model file's config comes from outside: each size has a ceiling well above any trained
// model's, so that a hostile or corrupt file is refused before its layers are allocated (a
// niu_hidden of 2^20 would ask for terabytes).
struct IntField {
  const char* name;
  int BehaviorNetConfig::*member;
  int max;
};
constexpr int kMaxWidth = 1024;  // layer widths, channels
constexpr IntField kIntFields[] = {
    {"frames", &BehaviorNetConfig::frames, 200},
    {"maneuver_features", &BehaviorNetConfig::maneuver_features, 64},
    {"connection_features", &BehaviorNetConfig::connection_features, 64},
    {"neighbors", &BehaviorNetConfig::neighbors, 64},
    {"encoding", &BehaviorNetConfig::encoding, kMaxWidth},
    {"piu", &BehaviorNetConfig::piu, kMaxWidth},
    {"niu_hidden", &BehaviorNetConfig::niu_hidden, kMaxWidth},
    {"niu_output", &BehaviorNetConfig::niu_output, kMaxWidth},
    {"decoder_hidden", &BehaviorNetConfig::decoder_hidden, kMaxWidth},
    {"classes", &BehaviorNetConfig::classes, 64},
    {"embedding", &BehaviorNetConfig::embedding, kMaxWidth},
    {"lstm_encoding", &BehaviorNetConfig::lstm_encoding, kMaxWidth},
    {"dynamics_embedding", &BehaviorNetConfig::dynamics_embedding, kMaxWidth},
    {"social_embedding", &BehaviorNetConfig::social_embedding, kMaxWidth},
    {"conv1_channels", &BehaviorNetConfig::conv1_channels, kMaxWidth},
    {"conv2_channels", &BehaviorNetConfig::conv2_channels, kMaxWidth},
    {"area_hidden", &BehaviorNetConfig::area_hidden, kMaxWidth},
};
constexpr char kReluField[] = "niu_output_relu";

void CheckRows(std::span<const int> rows, int num_vehicles, const char* field) {
  for (std::size_t i = 0; i < rows.size(); ++i) {
    MPDM_CHECK_ARGUMENT(rows[i] >= 0 && rows[i] < num_vehicles, field,
                        "entry " + std::to_string(i) + " is row " + std::to_string(rows[i]) +
                            ", the batch has " + std::to_string(num_vehicles) + " vehicle rows");
  }
}

// Entries per target of a per-target array (0 if the array is empty).
int PerTarget(std::size_t size, int num_targets, const char* field) {
  if (size == 0) return 0;
  MPDM_CHECK_ARGUMENT(
      num_targets > 0 && size % static_cast<std::size_t>(num_targets) == 0, field,
      std::to_string(size) + " entries for " + std::to_string(num_targets) + " targets");
  return static_cast<int>(size / static_cast<std::size_t>(num_targets));
}

}  // namespace

void CheckConfig(const BehaviorNetConfig& config) {
  for (const IntField& f : kIntFields)
    MPDM_CHECK_ARGUMENT(config.*f.member > 0, std::string("config.") + f.name,
                        "must be positive, got " + std::to_string(config.*f.member));
}

std::string ConfigToJson(const BehaviorNetConfig& config) {
  nlohmann::ordered_json j = nlohmann::ordered_json::object();
  for (const IntField& f : kIntFields) j[f.name] = config.*f.member;
  j[kReluField] = config.niu_output_relu;
  return j.dump();
}

BehaviorNetConfig ConfigFromJson(std::string_view json) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(json);
  } catch (const nlohmann::json::exception& e) {
    ThrowInvalidArgument("config", std::string("not valid JSON: ") + e.what());
  }
  CheckArgument(j.is_object(), "config", "not a JSON object");
  BehaviorNetConfig config;
  for (const auto& item : j.items()) {
    // Not a structured binding: clang 14 cannot capture one in the lambda below.
    const std::string& key = item.key();
    const nlohmann::json& value = item.value();
    if (key == kReluField) {
      CheckArgument(value.is_boolean(), key, "must be true or false");
      config.niu_output_relu = value.get<bool>();
      continue;
    }
    const auto* f = std::find_if(std::begin(kIntFields), std::end(kIntFields),
                                 [&](const IntField& x) { return key == x.name; });
    CheckArgument(f != std::end(kIntFields), key, "is no config field");
    CheckArgument(value.is_number_integer() && value.get<std::int64_t>() > 0 &&
                      value.get<std::int64_t>() <= f->max,
                  key, "must be a positive integer up to " + std::to_string(f->max));
    config.*f->member = value.get<int>();
  }
  return config;
}

void CheckBatch(const BehaviorBatch& batch, const BehaviorNetConfig& config, bool with_neighbors) {
  const Eigen::Index columns = Eigen::Index{config.frames} * config.maneuver_features;
  MPDM_CHECK_ARGUMENT(batch.maneuver.cols() == columns, "batch.maneuver",
                      std::to_string(batch.maneuver.cols()) + " columns, the model expects " +
                          std::to_string(config.frames) + " frames x " +
                          std::to_string(config.maneuver_features) + " features");
  const int vehicles = batch.num_vehicles();
  CheckRows(batch.target_row, vehicles, "batch.target_row");
  if (!with_neighbors) return;
  const std::size_t pairs = batch.target_row.size() * static_cast<std::size_t>(config.neighbors);
  MPDM_CHECK_ARGUMENT(batch.neighbor_row.size() == pairs, "batch.neighbor_row",
                      std::to_string(batch.neighbor_row.size()) + " entries, expected " +
                          std::to_string(batch.num_targets()) + " targets x " +
                          std::to_string(config.neighbors) + " neighbours");
  CheckRows(batch.neighbor_row, vehicles, "batch.neighbor_row");
  MPDM_CHECK_ARGUMENT(static_cast<std::size_t>(batch.connection.rows()) == pairs &&
                          batch.connection.cols() == config.connection_features,
                      "batch.connection",
                      "is " + std::to_string(batch.connection.rows()) + " x " +
                          std::to_string(batch.connection.cols()) + ", expected " +
                          std::to_string(pairs) + " x " +
                          std::to_string(config.connection_features));
}

std::vector<std::string> BehaviorNetKinds() { return {"vbin", "vlstm", "slstm", "clstm", "simp"}; }

template <typename T>
std::unique_ptr<BehaviorNet<T>> MakeBehaviorNet(std::string_view kind,
                                                const BehaviorNetConfig& config,
                                                std::uint64_t seed) {
  if (kind == "vbin") return MakeVbin<T>(config, seed);
  if (kind == "vlstm") return MakeVlstm<T>(config, seed);
  if (kind == "slstm") return MakeSlstm<T>(config, seed);
  if (kind == "clstm") return MakeClstm<T>(config, seed);
  if (kind == "simp") return MakeSimp<T>(config, seed);
  std::string known;
  for (const std::string& k : BehaviorNetKinds()) known += (known.empty() ? "" : ", ") + k;
  ThrowInvalidArgument(
      "kind", "unknown behaviour network '" + std::string(kind) + "' (known: " + known + ")");
}

template <typename T>
void BehaviorNet<T>::CheckBackward(const nn::Matrix<T>& dlogits, int targets, bool training,
                                   bool* forward_done) const {
  if (!training) throw std::logic_error(kind() + ": Backward in inference mode");
  if (!*forward_done) throw std::logic_error(kind() + ": Backward without a Forward");
  *forward_done = false;
  MPDM_CHECK_ARGUMENT(dlogits.rows() == targets && dlogits.cols() == config_.classes, "dlogits",
                      "is " + std::to_string(dlogits.rows()) + " x " +
                          std::to_string(dlogits.cols()) + ", expected " + std::to_string(targets) +
                          " x " + std::to_string(config_.classes));
}

template <typename T>
bool BehaviorNet<T>::BeginForward(const BehaviorBatch& batch, bool with_neighbors,
                                  nn::Matrix<T>& logits, int* targets, bool* forward_done) const {
  CheckBatch(batch, config_, with_neighbors);
  *targets = batch.num_targets();
  *forward_done = *targets == 0;
  if (*targets > 0) return true;
  logits.resize(0, config_.classes);
  return false;
}

template <typename T>
std::unique_ptr<BehaviorNet<T>> BehaviorNet<T>::Clone() const {
  std::unique_ptr<BehaviorNet<T>> copy = MakeBehaviorNet<T>(kind(), config_, 0);
  copy->parameters().CopyValuesFrom(params_);
  return copy;
}

BehaviorBatch SubBatch(const BehaviorBatch& batch, int first, int count) {
  const int targets = batch.num_targets();
  MPDM_CHECK_ARGUMENT(first >= 0 && count >= 0 && first + count <= targets, "SubBatch",
                      "targets [" + std::to_string(first) + ", " + std::to_string(first + count) +
                          ") of " + std::to_string(targets));
  const int k = PerTarget(batch.neighbor_row.size(), targets, "batch.neighbor_row");
  const int g = PerTarget(batch.grid_row.size(), targets, "batch.grid_row");
  const int c =
      PerTarget(static_cast<std::size_t>(batch.connection.rows()), targets, "batch.connection");
  const int a = PerTarget(static_cast<std::size_t>(batch.areas.rows()), targets, "batch.areas");
  const int av = PerTarget(batch.area_valid.size(), targets, "batch.area_valid");
  const int l = PerTarget(batch.label.size(), targets, "batch.label");
  const int vehicles = batch.num_vehicles();
  CheckRows(batch.target_row, vehicles, "batch.target_row");
  CheckRows(batch.neighbor_row, vehicles, "batch.neighbor_row");
  for (int row : batch.grid_row)
    MPDM_CHECK_ARGUMENT(row >= -1 && row < vehicles, "batch.grid_row",
                        "row " + std::to_string(row) + " out of range");

  std::vector<int> remap(static_cast<std::size_t>(vehicles), -1);
  auto mark = [&](std::span<const int> rows, int per_target) {
    for (int i = first * per_target; i < (first + count) * per_target; ++i)
      if (rows[i] >= 0) remap[rows[i]] = 0;
  };
  mark(batch.target_row, 1);
  mark(batch.neighbor_row, k);
  mark(batch.grid_row, g);
  std::vector<int> used;
  for (int v = 0; v < vehicles; ++v) {
    if (remap[v] < 0) continue;
    remap[v] = static_cast<int>(used.size());
    used.push_back(v);
  }
  auto renumber = [&](const std::vector<int>& rows, int per_target) {
    std::vector<int> out;
    for (int i = first * per_target; i < (first + count) * per_target; ++i)
      out.push_back(rows[i] >= 0 ? remap[rows[i]] : -1);
    return out;
  };
  auto slice = [&](const auto& v, int per_target) {
    using V = std::decay_t<decltype(v)>;
    return V(v.begin() + first * per_target, v.begin() + (first + count) * per_target);
  };

  BehaviorBatch out;
  out.maneuver = batch.maneuver(used, Eigen::all);
  out.target_row = renumber(batch.target_row, 1);
  out.neighbor_row = renumber(batch.neighbor_row, k);
  out.connection = batch.connection.middleRows(Eigen::Index{first} * c, Eigen::Index{count} * c);
  out.grid_row = renumber(batch.grid_row, g);
  out.areas = batch.areas.middleRows(Eigen::Index{first} * a, Eigen::Index{count} * a);
  if (batch.areas.rows() == 0) out.areas.resize(0, batch.areas.cols());
  if (batch.connection.rows() == 0) out.connection.resize(0, batch.connection.cols());
  out.area_valid = slice(batch.area_valid, av);
  out.label = slice(batch.label, l);
  return out;
}

void SaveBehaviorNet(const std::string& path, const BehaviorNet<float>& net,
                     const std::map<std::string, std::string>& metadata) {
  Safetensors file;
  for (const auto& [key, value] : metadata) {
    MPDM_CHECK_ARGUMENT(!key.starts_with("mpdm."), "metadata",
                        "key '" + key + "' uses the reserved prefix mpdm.");
    file.metadata[key] = value;
  }
  file.metadata[kKindKey] = net.kind();
  file.metadata[kConfigKey] = ConfigToJson(net.config());
  AppendParameters(net.parameters(), "", file);
  WriteSafetensors(path, file);
}

std::unique_ptr<BehaviorNet<float>> BehaviorNetFromSafetensors(const Safetensors& file,
                                                               const std::string& file_name) {
  const auto kind = file.metadata.find(kKindKey);
  const auto config_text = file.metadata.find(kConfigKey);
  if (kind == file.metadata.end() || config_text == file.metadata.end())
    throw FileError(file_name, 0,
                    std::string("metadata lacks '") + kKindKey + "' or '" + kConfigKey +
                        "' (not a behaviour network file?)");
  std::unique_ptr<BehaviorNet<float>> net;
  try {
    net = MakeBehaviorNet<float>(kind->second, ConfigFromJson(config_text->second), 0);
  } catch (const std::invalid_argument& e) {
    throw FileError(file_name, 0, std::string("metadata: ") + e.what());
  }
  AssignParameters(file, file_name, "", net->parameters());
  return net;
}

std::unique_ptr<BehaviorNet<float>> LoadBehaviorNet(const std::string& path,
                                                    std::map<std::string, std::string>* metadata) {
  const Safetensors file = ReadSafetensors(path);
  std::unique_ptr<BehaviorNet<float>> net = BehaviorNetFromSafetensors(file, path);
  if (metadata != nullptr) *metadata = file.metadata;
  return net;
}

template class BehaviorNet<float>;
template class BehaviorNet<double>;
template std::unique_ptr<BehaviorNet<float>> MakeBehaviorNet<float>(std::string_view,
                                                                    const BehaviorNetConfig&,
                                                                    std::uint64_t);
template std::unique_ptr<BehaviorNet<double>> MakeBehaviorNet<double>(std::string_view,
                                                                      const BehaviorNetConfig&,
                                                                      std::uint64_t);

}  // namespace mpdm
