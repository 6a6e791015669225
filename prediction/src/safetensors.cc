#include "mpdm/prediction/safetensors.h"

#include <algorithm>
#include <bit>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <set>
#include <sstream>
#include <stdexcept>
#include <type_traits>

#include <nlohmann/json.hpp>

#include "mpdm/common/error.h"

namespace mpdm {

namespace {

constexpr std::string_view kMetadataKey = "__metadata__";
// The reference implementation's limit: a larger header is an attack or a broken file.
constexpr std::uint64_t kMaxHeaderBytes = 100u << 20;

std::string ShapeText(const std::vector<std::int64_t>& shape) {
  std::string s = "[";
  for (std::size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  return s + "]";
}

// Host <-> little-endian element copies (a no-op swap on the usual hosts).
template <typename T>
void CopyElements(const std::uint8_t* from, T* to, std::size_t n) {
  std::memcpy(to, from, n * sizeof(T));
  if constexpr (std::endian::native == std::endian::big) {
    for (std::size_t i = 0; i < n; ++i) {
      auto* b = reinterpret_cast<std::uint8_t*>(to + i);
      std::reverse(b, b + sizeof(T));
    }
  }
}

template <typename T>
void StoreElements(const T* from, std::uint8_t* to, std::size_t n) {
  std::memcpy(to, from, n * sizeof(T));
  if constexpr (std::endian::native == std::endian::big) {
    for (std::size_t i = 0; i < n; ++i) std::reverse(to + i * sizeof(T), to + (i + 1) * sizeof(T));
  }
}

template <typename T>
constexpr DType DTypeOf() {
  static_assert(std::is_same_v<T, float> || std::is_same_v<T, double>);
  return std::is_same_v<T, float> ? DType::kF32 : DType::kF64;
}

std::string ReadWholeFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw FileError(path, 0, std::string("cannot open: ") + std::strerror(errno));
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw FileError(path, 0, "read error");
  return bytes;
}

// Rejects duplicate keys (nlohmann keeps the last one silently): a file with two tensors of one
// name is ambiguous.
class DuplicateKeyGuard {
 public:
  explicit DuplicateKeyGuard(const std::string& file) : file_(file) {}
  bool operator()(int /*depth*/, nlohmann::json::parse_event_t event, nlohmann::json& parsed) {
    using Event = nlohmann::json::parse_event_t;
    if (event == Event::object_start) {
      keys_.emplace_back();
    } else if (event == Event::object_end) {
      if (!keys_.empty()) keys_.pop_back();
    } else if (event == Event::key && !keys_.empty()) {
      const std::string key = parsed.get<std::string>();
      if (!keys_.back().insert(key).second)
        throw FileError(file_, 0, "header has the key '" + key + "' twice");
    }
    return true;
  }

 private:
  const std::string& file_;
  std::vector<std::set<std::string>> keys_;
};

std::uint64_t UnsignedField(const nlohmann::json& v, const std::string& file,
                            const std::string& what) {
  if (!v.is_number_unsigned()) throw FileError(file, 0, what + " is not a non-negative integer");
  return v.get<std::uint64_t>();
}

SafeTensor ParseTensorInfo(const std::string& name, const nlohmann::json& info,
                           std::string_view data, const std::string& file, std::uint64_t* begin_out,
                           std::uint64_t* end_out) {
  const std::string where = "tensor '" + name + "'";
  if (!info.is_object()) throw FileError(file, 0, where + ": entry is not an object");
  for (const auto& [key, unused] : info.items()) {
    if (key != "dtype" && key != "shape" && key != "data_offsets")
      throw FileError(file, 0, where + ": unexpected key '" + key + "'");
  }
  for (const char* key : {"dtype", "shape", "data_offsets"}) {
    if (!info.contains(key)) throw FileError(file, 0, where + ": lacks \"" + key + "\"");
  }
  SafeTensor t;
  t.name = name;
  const nlohmann::json& dtype = info.at("dtype");
  if (!dtype.is_string()) throw FileError(file, 0, where + ": dtype is not a string");
  const std::string dtype_name = dtype.get<std::string>();
  if (dtype_name == "F32") {
    t.dtype = DType::kF32;
  } else if (dtype_name == "F64") {
    t.dtype = DType::kF64;
  } else {
    throw FileError(file, 0, where + ": dtype '" + dtype_name + "' is not supported (F32, F64)");
  }

  const nlohmann::json& shape = info.at("shape");
  if (!shape.is_array()) throw FileError(file, 0, where + ": shape is not an array");
  std::uint64_t numel = 1;
  bool overflow = false;
  for (const nlohmann::json& dim : shape) {
    const std::uint64_t d = UnsignedField(dim, file, where + ": a shape dimension");
    if (d > static_cast<std::uint64_t>(INT64_MAX)) overflow = true;
    overflow = overflow || __builtin_mul_overflow(numel, d, &numel);
    t.shape.push_back(static_cast<std::int64_t>(d));
  }
  std::uint64_t bytes = 0;
  overflow = overflow || __builtin_mul_overflow(numel, DTypeSize(t.dtype), &bytes);
  if (overflow) throw FileError(file, 0, where + ": shape " + ShapeText(t.shape) + " overflows");

  const nlohmann::json& offsets = info.at("data_offsets");
  if (!offsets.is_array() || offsets.size() != 2)
    throw FileError(file, 0, where + ": data_offsets is not [begin, end]");
  const std::uint64_t begin = UnsignedField(offsets[0], file, where + ": data_offsets begin");
  const std::uint64_t end = UnsignedField(offsets[1], file, where + ": data_offsets end");
  const std::string range = "[" + std::to_string(begin) + ", " + std::to_string(end) + ")";
  if (end < begin)
    throw FileError(file, 0, where + ": data_offsets " + range + " end before begin");
  if (end > data.size())
    throw FileError(file, 0,
                    where + ": data_offsets " + range + " beyond the " +
                        std::to_string(data.size()) + " bytes of data");
  if (end - begin != bytes)
    throw FileError(file, 0,
                    where + ": shape " + ShapeText(t.shape) + " of " + dtype_name + " needs " +
                        std::to_string(bytes) + " bytes, data_offsets " + range + " hold " +
                        std::to_string(end - begin));
  t.data.assign(data.begin() + static_cast<std::ptrdiff_t>(begin),
                data.begin() + static_cast<std::ptrdiff_t>(end));
  *begin_out = begin;
  *end_out = end;
  return t;
}

}  // namespace

const char* ToString(DType dtype) { return dtype == DType::kF32 ? "F32" : "F64"; }

std::size_t DTypeSize(DType dtype) { return dtype == DType::kF32 ? 4 : 8; }

std::int64_t SafeTensor::numel() const {
  std::int64_t n = 1;
  for (std::int64_t d : shape) n *= d;
  return n;
}

const SafeTensor* Safetensors::Find(std::string_view name) const {
  for (const SafeTensor& t : tensors)
    if (t.name == name) return &t;
  return nullptr;
}

template <typename T>
SafeTensor MatrixToTensor(std::string name, const nn::Matrix<T>& m) {
  SafeTensor t;
  t.name = std::move(name);
  t.dtype = DTypeOf<T>();
  t.shape = {m.rows(), m.cols()};
  t.data.resize(static_cast<std::size_t>(m.size()) * sizeof(T));
  StoreElements(m.data(), t.data.data(), static_cast<std::size_t>(m.size()));
  return t;
}

template <typename T>
nn::Matrix<T> TensorToMatrix(const SafeTensor& tensor) {
  MPDM_CHECK_ARGUMENT(tensor.shape.size() == 2, tensor.name,
                      "shape " + ShapeText(tensor.shape) + " is not 2-D");
  MPDM_CHECK_ARGUMENT(
      tensor.data.size() == static_cast<std::size_t>(tensor.numel()) * DTypeSize(tensor.dtype),
      tensor.name, "data size does not match the shape");
  nn::Matrix<T> m(tensor.shape[0], tensor.shape[1]);
  const auto n = static_cast<std::size_t>(m.size());
  if (tensor.dtype == DTypeOf<T>()) {
    CopyElements(tensor.data.data(), m.data(), n);
  } else if (tensor.dtype == DType::kF32) {
    nn::Matrix<float> f(m.rows(), m.cols());
    CopyElements(tensor.data.data(), f.data(), n);
    m = f.cast<T>();
  } else {
    nn::Matrix<double> d(m.rows(), m.cols());
    CopyElements(tensor.data.data(), d.data(), n);
    m = d.cast<T>();
  }
  return m;
}

std::string SerializeSafetensors(const Safetensors& file) {
  nlohmann::ordered_json header = nlohmann::ordered_json::object();
  if (!file.metadata.empty()) {
    nlohmann::ordered_json meta = nlohmann::ordered_json::object();
    for (const auto& [key, value] : file.metadata) meta[key] = value;
    header[std::string(kMetadataKey)] = std::move(meta);
  }
  std::set<std::string> names;
  std::uint64_t offset = 0;
  for (const SafeTensor& t : file.tensors) {
    CheckArgument(!t.name.empty(), "tensor name", "must not be empty");
    MPDM_CHECK_ARGUMENT(t.name != kMetadataKey, t.name, "is reserved for the metadata");
    MPDM_CHECK_ARGUMENT(names.insert(t.name).second, t.name, "appears twice");
    for (std::int64_t d : t.shape)
      MPDM_CHECK_ARGUMENT(d >= 0, t.name, "negative dimension in " + ShapeText(t.shape));
    MPDM_CHECK_ARGUMENT(t.data.size() == static_cast<std::size_t>(t.numel()) * DTypeSize(t.dtype),
                        t.name,
                        std::to_string(t.data.size()) + " bytes do not fit shape " +
                            ShapeText(t.shape) + " of " + ToString(t.dtype));
    header[t.name] = {{"dtype", ToString(t.dtype)},
                      {"shape", t.shape},
                      {"data_offsets", {offset, offset + t.data.size()}}};
    offset += t.data.size();
  }
  std::string json;
  try {
    json = header.dump();
  } catch (const nlohmann::json::exception& e) {
    ThrowInvalidArgument("metadata", std::string("cannot be written as JSON: ") + e.what());
  }
  // Padding keeps the data 8-byte aligned for readers that map the file.
  json.append((8 - json.size() % 8) % 8, ' ');
  std::string out;
  out.reserve(8 + json.size() + offset);
  std::uint8_t length[8];
  const std::uint64_t n = json.size();
  for (int i = 0; i < 8; ++i) length[i] = static_cast<std::uint8_t>(n >> (8 * i));
  out.append(reinterpret_cast<const char*>(length), 8);
  out += json;
  for (const SafeTensor& t : file.tensors)
    out.append(reinterpret_cast<const char*>(t.data.data()), t.data.size());
  return out;
}

Safetensors ParseSafetensors(std::string_view bytes, const std::string& file_name) {
  const std::string& f = file_name;
  if (bytes.size() < 8)
    throw FileError(f, 0,
                    "truncated: " + std::to_string(bytes.size()) +
                        " bytes, shorter than the 8-byte header length");
  std::uint64_t n = 0;
  for (int i = 0; i < 8; ++i) n |= std::uint64_t{static_cast<std::uint8_t>(bytes[i])} << (8 * i);
  if (n > bytes.size() - 8)
    throw FileError(f, 0,
                    "header length " + std::to_string(n) + " exceeds the " +
                        std::to_string(bytes.size() - 8) + " bytes after it (truncated file?)");
  if (n > kMaxHeaderBytes)
    throw FileError(f, 0, "header length " + std::to_string(n) + " is implausibly large");
  const std::string_view header_text = bytes.substr(8, n);
  const std::string_view data = bytes.substr(8 + n);
  if (header_text.empty() || header_text[0] != '{')
    throw FileError(f, 0, "header is not a JSON object (does not start with '{')");

  nlohmann::json header;
  try {
    header = nlohmann::json::parse(header_text, DuplicateKeyGuard(f));
  } catch (const nlohmann::json::exception& e) {
    throw FileError(f, 0, std::string("header is not valid JSON: ") + e.what());
  }
  if (!header.is_object()) throw FileError(f, 0, "header is not a JSON object");

  Safetensors out;
  struct Range {
    std::uint64_t begin, end;
    std::size_t index;
  };
  std::vector<Range> ranges;
  for (const auto& [key, value] : header.items()) {
    if (key == kMetadataKey) {
      if (!value.is_object()) throw FileError(f, 0, "__metadata__ is not an object");
      for (const auto& [mkey, mvalue] : value.items()) {
        if (!mvalue.is_string())
          throw FileError(f, 0, "__metadata__ '" + mkey + "' is not a string");
        out.metadata[mkey] = mvalue.get<std::string>();
      }
      continue;
    }
    Range r{};
    out.tensors.push_back(ParseTensorInfo(key, value, data, f, &r.begin, &r.end));
    r.index = out.tensors.size() - 1;
    ranges.push_back(r);
  }

  std::stable_sort(ranges.begin(), ranges.end(), [](const Range& a, const Range& b) {
    return a.begin != b.begin ? a.begin < b.begin : a.end < b.end;
  });
  std::uint64_t expected = 0;
  std::string previous;
  for (const Range& r : ranges) {
    const std::string& name = out.tensors[r.index].name;
    if (r.begin < expected)
      throw FileError(f, 0, "tensors '" + previous + "' and '" + name + "' overlap");
    if (r.begin > expected)
      throw FileError(f, 0,
                      "bytes [" + std::to_string(expected) + ", " + std::to_string(r.begin) +
                          ") of the data belong to no tensor");
    expected = r.end;
    previous = name;
  }
  if (expected != data.size())
    throw FileError(f, 0,
                    std::to_string(data.size() - expected) +
                        " bytes of data after the last tensor belong to no tensor");

  std::vector<SafeTensor> ordered;
  ordered.reserve(ranges.size());
  for (const Range& r : ranges) ordered.push_back(std::move(out.tensors[r.index]));
  out.tensors = std::move(ordered);
  return out;
}

void WriteSafetensors(const std::string& path, const Safetensors& file) {
  const std::string bytes = SerializeSafetensors(file);
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw FileError(path, 0, std::string("cannot create: ") + std::strerror(errno));
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    out.close();
    if (!out) {
      std::remove(tmp.c_str());
      throw FileError(path, 0, "write error");
    }
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string reason = std::strerror(errno);
    std::remove(tmp.c_str());
    throw FileError(path, 0, "cannot replace: " + reason);
  }
}

Safetensors ReadSafetensors(const std::string& path) {
  return ParseSafetensors(ReadWholeFile(path), path);
}

// ---------------------------------------------------------------------------------------------
// Parameter sets

template <typename T>
void AppendParameters(const nn::ParameterSet<T>& params, std::string_view prefix,
                      Safetensors& file) {
  for (int i = 0; i < params.size(); ++i)
    file.tensors.push_back(MatrixToTensor(std::string(prefix) + params[i].name, params[i].value));
}

template <typename T>
void AssignParameters(const Safetensors& file, const std::string& file_name,
                      std::string_view prefix, nn::ParameterSet<T>& params) {
  std::vector<const SafeTensor*> source(params.size());
  for (int i = 0; i < params.size(); ++i) {
    const nn::Parameter<T>& p = params[i];
    const std::string name = std::string(prefix) + p.name;
    const SafeTensor* t = file.Find(name);
    if (t == nullptr)
      throw FileError(file_name, 0, "tensor '" + name + "' is missing (the model needs it)");
    const std::vector<std::int64_t> expected = {p.value.rows(), p.value.cols()};
    if (t->shape != expected)
      throw FileError(file_name, 0,
                      "tensor '" + name + "' has shape " + ShapeText(t->shape) +
                          ", the model expects " + ShapeText(expected));
    source[i] = t;
  }
  for (const SafeTensor& t : file.tensors) {
    if (!t.name.starts_with(prefix)) continue;
    if (params.Find(std::string_view(t.name).substr(prefix.size())) == nullptr)
      throw FileError(file_name, 0, "unexpected tensor '" + t.name + "' (not in the model)");
  }
  for (int i = 0; i < params.size(); ++i) params[i].value = TensorToMatrix<T>(*source[i]);
}

template <typename T>
void SaveParameters(const std::string& path, const nn::ParameterSet<T>& params,
                    const std::map<std::string, std::string>& metadata) {
  Safetensors file;
  file.metadata = metadata;
  AppendParameters(params, "", file);
  WriteSafetensors(path, file);
}

template <typename T>
std::map<std::string, std::string> LoadParameters(const std::string& path,
                                                  nn::ParameterSet<T>& params) {
  const Safetensors file = ReadSafetensors(path);
  AssignParameters(file, path, "", params);
  return file.metadata;
}

template SafeTensor MatrixToTensor<float>(std::string, const nn::Matrix<float>&);
template SafeTensor MatrixToTensor<double>(std::string, const nn::Matrix<double>&);
template nn::Matrix<float> TensorToMatrix<float>(const SafeTensor&);
template nn::Matrix<double> TensorToMatrix<double>(const SafeTensor&);
template void AppendParameters<float>(const nn::ParameterSet<float>&, std::string_view,
                                      Safetensors&);
template void AppendParameters<double>(const nn::ParameterSet<double>&, std::string_view,
                                       Safetensors&);
template void AssignParameters<float>(const Safetensors&, const std::string&, std::string_view,
                                      nn::ParameterSet<float>&);
template void AssignParameters<double>(const Safetensors&, const std::string&, std::string_view,
                                       nn::ParameterSet<double>&);
template void SaveParameters<float>(const std::string&, const nn::ParameterSet<float>&,
                                    const std::map<std::string, std::string>&);
template void SaveParameters<double>(const std::string&, const nn::ParameterSet<double>&,
                                     const std::map<std::string, std::string>&);
template std::map<std::string, std::string> LoadParameters<float>(const std::string&,
                                                                  nn::ParameterSet<float>&);
template std::map<std::string, std::string> LoadParameters<double>(const std::string&,
                                                                   nn::ParameterSet<double>&);

// ---------------------------------------------------------------------------------------------
// SHA-256 (FIPS 180-4, section 6.2)

namespace {

constexpr std::array<std::uint32_t, 64> kRound = {
    0x428a2f98, 0x71374491, 0xb5c0fbcf, 0xe9b5dba5, 0x3956c25b, 0x59f111f1, 0x923f82a4, 0xab1c5ed5,
    0xd807aa98, 0x12835b01, 0x243185be, 0x550c7dc3, 0x72be5d74, 0x80deb1fe, 0x9bdc06a7, 0xc19bf174,
    0xe49b69c1, 0xefbe4786, 0x0fc19dc6, 0x240ca1cc, 0x2de92c6f, 0x4a7484aa, 0x5cb0a9dc, 0x76f988da,
    0x983e5152, 0xa831c66d, 0xb00327c8, 0xbf597fc7, 0xc6e00bf3, 0xd5a79147, 0x06ca6351, 0x14292967,
    0x27b70a85, 0x2e1b2138, 0x4d2c6dfc, 0x53380d13, 0x650a7354, 0x766a0abb, 0x81c2c92e, 0x92722c85,
    0xa2bfe8a1, 0xa81a664b, 0xc24b8b70, 0xc76c51a3, 0xd192e819, 0xd6990624, 0xf40e3585, 0x106aa070,
    0x19a4c116, 0x1e376c08, 0x2748774c, 0x34b0bcb5, 0x391c0cb3, 0x4ed8aa4a, 0x5b9cca4f, 0x682e6ff3,
    0x748f82ee, 0x78a5636f, 0x84c87814, 0x8cc70208, 0x90befffa, 0xa4506ceb, 0xbef9a3f7, 0xc67178f2};

}  // namespace

Sha256::Sha256()
    : state_{0x6a09e667, 0xbb67ae85, 0x3c6ef372, 0xa54ff53a,
             0x510e527f, 0x9b05688c, 0x1f83d9ab, 0x5be0cd19} {}

void Sha256::Block(const std::uint8_t* block) {
  std::array<std::uint32_t, 64> w;
  for (int i = 0; i < 16; ++i) {
    w[i] = std::uint32_t{block[4 * i]} << 24 | std::uint32_t{block[4 * i + 1]} << 16 |
           std::uint32_t{block[4 * i + 2]} << 8 | std::uint32_t{block[4 * i + 3]};
  }
  for (int i = 16; i < 64; ++i) {
    const std::uint32_t s0 = std::rotr(w[i - 15], 7) ^ std::rotr(w[i - 15], 18) ^ (w[i - 15] >> 3);
    const std::uint32_t s1 = std::rotr(w[i - 2], 17) ^ std::rotr(w[i - 2], 19) ^ (w[i - 2] >> 10);
    w[i] = w[i - 16] + s0 + w[i - 7] + s1;
  }
  std::uint32_t a = state_[0], b = state_[1], c = state_[2], d = state_[3];
  std::uint32_t e = state_[4], f = state_[5], g = state_[6], h = state_[7];
  for (int i = 0; i < 64; ++i) {
    const std::uint32_t s1 = std::rotr(e, 6) ^ std::rotr(e, 11) ^ std::rotr(e, 25);
    const std::uint32_t ch = (e & f) ^ (~e & g);
    const std::uint32_t t1 = h + s1 + ch + kRound[i] + w[i];
    const std::uint32_t s0 = std::rotr(a, 2) ^ std::rotr(a, 13) ^ std::rotr(a, 22);
    const std::uint32_t maj = (a & b) ^ (a & c) ^ (b & c);
    const std::uint32_t t2 = s0 + maj;
    h = g;
    g = f;
    f = e;
    e = d + t1;
    d = c;
    c = b;
    b = a;
    a = t1 + t2;
  }
  state_[0] += a;
  state_[1] += b;
  state_[2] += c;
  state_[3] += d;
  state_[4] += e;
  state_[5] += f;
  state_[6] += g;
  state_[7] += h;
}

void Sha256::Update(const void* data, std::size_t size) {
  const auto* p = static_cast<const std::uint8_t*>(data);
  length_ += size;
  if (buffered_ > 0) {
    const std::size_t take = std::min(size, buffer_.size() - buffered_);
    std::memcpy(buffer_.data() + buffered_, p, take);
    buffered_ += take;
    p += take;
    size -= take;
    if (buffered_ < buffer_.size()) return;
    Block(buffer_.data());
    buffered_ = 0;
  }
  for (; size >= 64; p += 64, size -= 64) Block(p);
  if (size > 0) std::memcpy(buffer_.data(), p, size);
  buffered_ = size;
}

std::array<std::uint8_t, 32> Sha256::Finish() {
  const std::uint64_t bits = length_ * 8;
  const std::uint8_t one = 0x80;
  Update(&one, 1);
  const std::uint8_t zero = 0;
  while (buffered_ != 56) Update(&zero, 1);
  std::uint8_t length[8];
  for (int i = 0; i < 8; ++i) length[i] = static_cast<std::uint8_t>(bits >> (56 - 8 * i));
  Update(length, 8);
  std::array<std::uint8_t, 32> digest;
  for (int i = 0; i < 8; ++i)
    for (int j = 0; j < 4; ++j)
      digest[4 * i + j] = static_cast<std::uint8_t>(state_[i] >> (24 - 8 * j));
  return digest;
}

std::string Sha256::FinishHex() {
  static constexpr char kHex[] = "0123456789abcdef";
  std::string s;
  for (std::uint8_t byte : Finish()) {
    s += kHex[byte >> 4];
    s += kHex[byte & 15];
  }
  return s;
}

std::string Sha256Hex(std::string_view data) {
  Sha256 sha;
  sha.Update(data);
  return sha.FinishHex();
}

std::string Sha256OfFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw FileError(path, 0, std::string("cannot open: ") + std::strerror(errno));
  Sha256 sha;
  std::vector<char> buffer(1 << 16);
  while (in) {
    in.read(buffer.data(), static_cast<std::streamsize>(buffer.size()));
    sha.Update(buffer.data(), static_cast<std::size_t>(in.gcount()));
  }
  if (in.bad()) throw FileError(path, 0, "read error");
  return sha.FinishHex();
}

}  // namespace mpdm
