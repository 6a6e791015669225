#pragma once
// safetensors files (Hugging Face's format, readable by the `safetensors` Python package and
// PyTorch) for model parameters and optimiser state, and SHA-256 digests of files and data.
//
// Layout: 8-byte little-endian header length N; N bytes of JSON
//   {"__metadata__": {"key": "value", ...},
//    "name": {"dtype": "F32", "shape": [r, c], "data_offsets": [begin, end]}, ...}
// padded with spaces to a multiple of 8; then the raw little-endian, row-major data, offsets
// relative to its start. As the reference implementation requires, the tensors' byte ranges,
// sorted, tile the data exactly (no overlap, no gap, nothing after the last one).

#include <array>
#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "mpdm/prediction/nn.h"

namespace mpdm {

// Element types this implementation reads and writes (the format knows more).
enum class DType { kF32, kF64 };
const char* ToString(DType dtype);  // "F32", "F64"
std::size_t DTypeSize(DType dtype);

struct SafeTensor {
  std::string name;
  DType dtype = DType::kF32;
  std::vector<std::int64_t> shape;  // outermost first; {} is a scalar
  std::vector<std::uint8_t> data;   // numel() * DTypeSize(dtype) bytes, little-endian

  std::int64_t numel() const;
};

struct Safetensors {
  std::vector<SafeTensor> tensors;  // written in this order; read: in the order of their data
  std::map<std::string, std::string> metadata;

  const SafeTensor* Find(std::string_view name) const;  // nullptr if absent
};

// A 2-D tensor [rows, cols] of a matrix: F32 for float, F64 for double.
template <typename T>
SafeTensor MatrixToTensor(std::string name, const nn::Matrix<T>& m);
// The matrix of a 2-D tensor (either dtype, converted). Throws std::invalid_argument otherwise.
template <typename T>
nn::Matrix<T> TensorToMatrix(const SafeTensor& tensor);

// The file's bytes. Throws std::invalid_argument for an empty, duplicate or reserved
// ("__metadata__") name, a data size that does not match the shape, or metadata that is not
// valid UTF-8.
std::string SerializeSafetensors(const Safetensors& file);
// Parses and validates `bytes`: header length against the size, JSON well-formed and without
// duplicate keys, the dtypes supported, shapes non-negative and consistent with the byte ranges,
// the ranges inside the data and tiling it, metadata values strings. Throws
// FileError(file_name, 0, reason) on the first problem.
Safetensors ParseSafetensors(std::string_view bytes, const std::string& file_name);

// Writes through a temporary file renamed into place, so a crash never leaves a truncated file.
// Throws FileError if the file cannot be written.
void WriteSafetensors(const std::string& path, const Safetensors& file);
Safetensors ReadSafetensors(const std::string& path);  // FileError: unreadable or invalid

// Parameter sets: tensor "PREFIX + parameter name" for each parameter, [rows, cols].
template <typename T>
void AppendParameters(const nn::ParameterSet<T>& params, std::string_view prefix,
                      Safetensors& file);
// Assigns every parameter from the tensor "PREFIX + name" of `file` (read from `file_name`, for
// the messages). Checks everything before changing anything: throws FileError naming the tensor
// if one is missing, has another shape, or if a tensor with the prefix is no parameter.
// Either dtype is accepted (converted).
template <typename T>
void AssignParameters(const Safetensors& file, const std::string& file_name,
                      std::string_view prefix, nn::ParameterSet<T>& params);
// One set per file, with the caller's metadata; Load returns the file's metadata.
template <typename T>
void SaveParameters(const std::string& path, const nn::ParameterSet<T>& params,
                    const std::map<std::string, std::string>& metadata = {});
template <typename T>
std::map<std::string, std::string> LoadParameters(const std::string& path,
                                                  nn::ParameterSet<T>& params);

// SHA-256 (FIPS 180-4).
class Sha256 {
 public:
  Sha256();
  void Update(const void* data, std::size_t size);
  void Update(std::string_view data) { Update(data.data(), data.size()); }
  // The digest; the object must not be updated afterwards.
  std::array<std::uint8_t, 32> Finish();
  std::string FinishHex();  // 64 lowercase hex digits

 private:
  void Block(const std::uint8_t* block);
  std::array<std::uint32_t, 8> state_;
  std::array<std::uint8_t, 64> buffer_{};
  std::size_t buffered_ = 0;
  std::uint64_t length_ = 0;  // bytes
};

std::string Sha256Hex(std::string_view data);
// Digest of a file's contents. Throws FileError if it cannot be read.
std::string Sha256OfFile(const std::string& path);

}  // namespace mpdm
