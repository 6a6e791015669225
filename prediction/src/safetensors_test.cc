#include "mpdm/prediction/safetensors.h"

#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <fstream>
#include <random>
#include <stdexcept>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "mpdm/common/error.h"

namespace mpdm {
namespace {

using ::testing::HasSubstr;

std::string TempPath(const std::string& name) {
  return ::testing::TempDir() + "safetensors_test_" + std::to_string(::getpid()) + "_" + name;
}

void WriteBytes(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

// A file from its parts, written by hand: the length prefix, the header as given (no padding
// unless it has some), the data.
std::string HandMade(const std::string& header, const std::string& data,
                     std::uint64_t length = ~std::uint64_t{0}) {
  if (length == ~std::uint64_t{0}) length = header.size();
  std::string out;
  for (int i = 0; i < 8; ++i) out += static_cast<char>((length >> (8 * i)) & 0xff);
  return out + header + data;
}

std::string LittleEndianFloats(std::initializer_list<float> values) {
  std::string out;
  for (float v : values) {
    std::uint32_t bits;
    std::memcpy(&bits, &v, 4);
    for (int i = 0; i < 4; ++i) out += static_cast<char>((bits >> (8 * i)) & 0xff);
  }
  return out;
}

// The reason of the FileError that parsing `bytes` throws ("" if none).
std::string ParseError(const std::string& bytes) {
  try {
    ParseSafetensors(bytes, "model.safetensors");
  } catch (const FileError& e) {
    EXPECT_EQ(e.file(), "model.safetensors");
    EXPECT_THAT(e.what(), HasSubstr("model.safetensors: "));
    return e.reason();
  }
  return "";
}

Safetensors Sample() {
  Safetensors file;
  nn::Matrix<float> a(2, 3);
  a << 1, 2, 3, 4, 5, -6.5f;
  nn::Matrix<double> b(1, 2);
  b << 0.1, -1e300;
  file.tensors.push_back(MatrixToTensor("fc.weight", a));
  file.tensors.push_back(MatrixToTensor("fc.bias", b));
  SafeTensor scalar;
  scalar.name = "scalar";
  scalar.shape = {};
  scalar.data.assign(4, 0);
  file.tensors.push_back(scalar);
  SafeTensor empty;
  empty.name = "empty";
  empty.shape = {0, 3};
  file.tensors.push_back(empty);
  file.metadata["config"] = R"({"piu": 64, "name": "v\"bin"})";  // JSON text as a value
  file.metadata["note"] = "tr\xC3\xA4ning";                      // UTF-8
  return file;
}

TEST(SafetensorsTest, RoundTripThroughAFile) {
  const std::string path = TempPath("round_trip.safetensors");
  const Safetensors file = Sample();
  WriteSafetensors(path, file);
  const Safetensors back = ReadSafetensors(path);
  EXPECT_EQ(back.metadata, file.metadata);
  ASSERT_EQ(back.tensors.size(), file.tensors.size());
  for (std::size_t i = 0; i < file.tensors.size(); ++i) {
    EXPECT_EQ(back.tensors[i].name, file.tensors[i].name);
    EXPECT_EQ(back.tensors[i].dtype, file.tensors[i].dtype);
    EXPECT_EQ(back.tensors[i].shape, file.tensors[i].shape);
    EXPECT_EQ(back.tensors[i].data, file.tensors[i].data);
  }
  const nn::Matrix<double> b = TensorToMatrix<double>(*back.Find("fc.bias"));
  EXPECT_EQ(b(0, 1), -1e300);
  EXPECT_EQ(TensorToMatrix<float>(*back.Find("fc.weight"))(1, 2), -6.5f);
  EXPECT_EQ(TensorToMatrix<double>(*back.Find("fc.weight"))(1, 0), 4.0);  // F32 read as double
  EXPECT_THROW(TensorToMatrix<float>(*back.Find("scalar")), std::invalid_argument);
  std::remove(path.c_str());
}

TEST(SafetensorsTest, WritesTheExactFormat) {
  Safetensors file;
  nn::Matrix<float> a(1, 2);
  a << 1.0f, 2.0f;
  file.tensors.push_back(MatrixToTensor("a", a));
  file.metadata["k"] = "v";
  const std::string bytes = SerializeSafetensors(file);
  std::uint64_t n = 0;
  for (int i = 0; i < 8; ++i) n |= std::uint64_t{static_cast<std::uint8_t>(bytes[i])} << (8 * i);
  EXPECT_EQ(n % 8, 0u);
  ASSERT_EQ(bytes.size(), 8 + n + 8);
  const std::string json =
      R"({"__metadata__":{"k":"v"},"a":{"dtype":"F32","shape":[1,2],"data_offsets":[0,8]}})";
  EXPECT_EQ(bytes.substr(8, json.size()), json);
  EXPECT_EQ(bytes.substr(8 + json.size(), n - json.size()), std::string(n - json.size(), ' '));
  EXPECT_EQ(bytes.substr(8 + n), LittleEndianFloats({1.0f, 2.0f}));
}

TEST(SafetensorsTest, ReadsAHandMadeFileWithoutPadding) {
  const std::string bytes = HandMade(R"({"b":{"dtype":"F32","shape":[2],"data_offsets":[8,16]},)"
                                     R"("a":{"dtype":"F32","shape":[1,2],"data_offsets":[0,8]}})",
                                     LittleEndianFloats({1, 2, 3, 4}));
  const Safetensors file = ParseSafetensors(bytes, "hand.safetensors");
  ASSERT_EQ(file.tensors.size(), 2u);
  EXPECT_EQ(file.tensors[0].name, "a");  // in the order of the data
  EXPECT_EQ(TensorToMatrix<float>(file.tensors[0]), (nn::Matrix<float>(1, 2) << 1, 2).finished());
  EXPECT_EQ(file.tensors[1].shape, std::vector<std::int64_t>{2});
  EXPECT_TRUE(file.metadata.empty());
}

TEST(SafetensorsTest, RejectsBrokenFilesWithTheReason) {
  const std::string good = SerializeSafetensors(Sample());
  EXPECT_EQ(ParseError(good), "");
  EXPECT_THAT(ParseError(good.substr(0, 5)), HasSubstr("truncated: 5 bytes"));
  EXPECT_THAT(ParseError(good.substr(0, 40)), HasSubstr("exceeds the 32 bytes after it"));
  EXPECT_THAT(ParseError(good.substr(0, good.size() - 4)), HasSubstr("beyond the"));
  EXPECT_THAT(ParseError(HandMade("{}", "", 1000)), HasSubstr("header length 1000 exceeds"));
  EXPECT_THAT(ParseError(HandMade(R"({"a": {"dtype": )", "")), HasSubstr("not valid JSON"));
  EXPECT_THAT(ParseError(HandMade("[1, 2]", "")), HasSubstr("not a JSON object"));
  EXPECT_THAT(ParseError(HandMade("", "")), HasSubstr("not a JSON object"));

  const std::string four = LittleEndianFloats({1});
  EXPECT_THAT(
      ParseError(HandMade(R"({"a":{"dtype":"F16","shape":[2],"data_offsets":[0,4]}})", four)),
      HasSubstr("tensor 'a': dtype 'F16' is not supported (F32, F64)"));
  EXPECT_THAT(
      ParseError(HandMade(R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,4]}})", four)),
      HasSubstr("tensor 'a': shape [2] of F32 needs 8 bytes, data_offsets [0, 4) hold 4"));
  EXPECT_THAT(
      ParseError(HandMade(R"({"a":{"dtype":"F32","shape":[-1],"data_offsets":[0,4]}})", four)),
      HasSubstr("not a non-negative integer"));
  EXPECT_THAT(
      ParseError(HandMade(R"({"a":{"dtype":"F32","shape":[1],"data_offsets":[4,0]}})", four)),
      HasSubstr("end before begin"));
  EXPECT_THAT(ParseError(HandMade(R"({"a":{"dtype":"F32","shape":[1]}})", four)),
              HasSubstr("lacks \"data_offsets\""));
  EXPECT_THAT(
      ParseError(HandMade(R"({"a":{"dtype":"F32","shape":[1],"data_offsets":[0,4],"x":1}})", four)),
      HasSubstr("unexpected key 'x'"));
  EXPECT_THAT(ParseError(HandMade(R"({"a":{"dtype":"F32","shape":[1],"data_offsets":[0,4]},)"
                                  R"("a":{"dtype":"F32","shape":[1],"data_offsets":[0,4]}})",
                                  four)),
              HasSubstr("key 'a' twice"));
  EXPECT_THAT(ParseError(HandMade(R"({"a":{"dtype":"F32","shape":[2],"data_offsets":[0,8]},)"
                                  R"("b":{"dtype":"F32","shape":[2],"data_offsets":[4,12]}})",
                                  LittleEndianFloats({1, 2, 3}))),
              HasSubstr("tensors 'a' and 'b' overlap"));
  EXPECT_THAT(ParseError(HandMade(R"({"a":{"dtype":"F32","shape":[1],"data_offsets":[4,8]}})",
                                  LittleEndianFloats({1, 2}))),
              HasSubstr("bytes [0, 4) of the data belong to no tensor"));
  EXPECT_THAT(ParseError(HandMade(R"({"a":{"dtype":"F32","shape":[1],"data_offsets":[0,4]}})",
                                  LittleEndianFloats({1, 2}))),
              HasSubstr("4 bytes of data after the last tensor"));
  EXPECT_THAT(ParseError(HandMade(R"({"__metadata__":{"epochs":3}})", "")),
              HasSubstr("__metadata__ 'epochs' is not a string"));
  EXPECT_THAT(
      ParseError(HandMade(R"({"a":{"dtype":"F32","shape":[4294967296,4294967296,4294967296],)"
                          R"("data_offsets":[0,4]}})",
                          four)),
      HasSubstr("overflows"));
}

TEST(SafetensorsTest, ReadingAMissingFileNamesIt) {
  const std::string path = TempPath("does_not_exist.safetensors");
  try {
    ReadSafetensors(path);
    FAIL();
  } catch (const FileError& e) {
    EXPECT_EQ(e.file(), path);
    EXPECT_THAT(e.reason(), HasSubstr("cannot open"));
  }
}

TEST(SafetensorsTest, SerializeRejectsInconsistentTensors) {
  Safetensors file;
  SafeTensor t;
  t.name = "a";
  t.shape = {2};
  t.data.assign(4, 0);  // F32 [2] needs 8
  file.tensors = {t};
  EXPECT_THROW(SerializeSafetensors(file), std::invalid_argument);
  t.data.assign(8, 0);
  file.tensors = {t, t};
  EXPECT_THROW(SerializeSafetensors(file), std::invalid_argument);  // duplicate
  t.name = "__metadata__";
  file.tensors = {t};
  EXPECT_THROW(SerializeSafetensors(file), std::invalid_argument);
  file.tensors.clear();
  file.metadata["bad"] = "\xFF\xFE";
  EXPECT_THROW(SerializeSafetensors(file), std::invalid_argument);
}

nn::ParameterSet<float> TwoLayer(int hidden) {
  nn::ParameterSet<float> p;
  std::mt19937_64 rng(1);
  p.Add("fc1.weight", hidden, 4).value.setRandom();
  p.Add("fc1.bias", 1, hidden).value.setRandom();
  p.Add("fc2.weight", 3, hidden).value.setRandom();
  return p;
}

TEST(ParameterFileTest, SaveLoadAndShapeMismatch) {
  const std::string path = TempPath("params.safetensors");
  nn::ParameterSet<float> saved = TwoLayer(5);
  SaveParameters(path, saved, {{"seed", "1"}});
  nn::ParameterSet<float> loaded = TwoLayer(5);
  for (int i = 0; i < loaded.size(); ++i) loaded[i].value.setZero();
  EXPECT_EQ(LoadParameters(path, loaded).at("seed"), "1");
  for (int i = 0; i < loaded.size(); ++i) EXPECT_EQ(loaded[i].value, saved[i].value);
  nn::ParameterSet<double> as_double;
  as_double.Add("fc1.weight", 5, 4);
  as_double.Add("fc1.bias", 1, 5);
  as_double.Add("fc2.weight", 3, 5);
  LoadParameters(path, as_double);
  EXPECT_EQ(as_double[2].value.cast<float>(), saved[2].value);

  nn::ParameterSet<float> wider = TwoLayer(6);
  const nn::Matrix<float> before = wider[0].value;
  try {
    LoadParameters(path, wider);
    FAIL();
  } catch (const FileError& e) {
    EXPECT_EQ(e.file(), path);
    EXPECT_EQ(e.reason(), "tensor 'fc1.weight' has shape [5, 4], the model expects [6, 4]");
  }
  EXPECT_EQ(wider[0].value, before);  // nothing assigned

  nn::ParameterSet<float> more = TwoLayer(5);
  more.Add("fc2.bias", 1, 3);
  try {
    LoadParameters(path, more);
    FAIL();
  } catch (const FileError& e) {
    EXPECT_THAT(e.reason(), HasSubstr("tensor 'fc2.bias' is missing"));
  }
  nn::ParameterSet<float> fewer;
  fewer.Add("fc1.weight", 5, 4);
  fewer.Add("fc1.bias", 1, 5);
  try {
    LoadParameters(path, fewer);
    FAIL();
  } catch (const FileError& e) {
    EXPECT_THAT(e.reason(), HasSubstr("unexpected tensor 'fc2.weight'"));
  }
  std::remove(path.c_str());
}

TEST(ParameterFileTest, SeveralSetsInOneFileByPrefix) {
  // A checkpoint: model and optimiser moments side by side.
  nn::ParameterSet<float> model = TwoLayer(3), moments = TwoLayer(3);
  moments[0].value.setConstant(7);
  Safetensors file;
  AppendParameters(model, "model.", file);
  AppendParameters(moments, "adam.m.", file);
  const Safetensors back = ParseSafetensors(SerializeSafetensors(file), "checkpoint");
  nn::ParameterSet<float> m2 = TwoLayer(3), mo2 = TwoLayer(3);
  AssignParameters(back, "checkpoint", "model.", m2);
  AssignParameters(back, "checkpoint", "adam.m.", mo2);
  EXPECT_EQ(m2[1].value, model[1].value);
  EXPECT_EQ(mo2[0].value, moments[0].value);
}

TEST(Sha256Test, FipsVectors) {
  // FIPS 180-2 appendix B and the usual companions.
  EXPECT_EQ(Sha256Hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(Sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(Sha256Hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(Sha256Hex("abcdefghbcdefghicdefghijdefghijkefghijklfghijklmghijklmnhijklmnoijklmnopjk"
                      "lmnopqklmnopqrlmnopqrsmnopqrstnopqrstu"),
            "cf5b16a778af8380036ce59e7b0492370b249b11e8f07a51afac45037afee9d1");
  EXPECT_EQ(Sha256Hex(std::string(1000000, 'a')),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(Sha256Test, PaddingBoundariesAndIncrementalUpdates) {
  const std::vector<std::pair<int, std::string>> vectors = {
      {55, "9f4390f8d30c2dd92ec9f095b65e2b9ae9b0a925a5258e241c9f1e910f734318"},
      {56, "b35439a4ac6f0948b6d6f9e3c6af0f5f590ce20f1bde7090ef7970686ec6738a"},
      {63, "7d3e74a05d7db15bce4ad9ec0658ea98e3f06eeecf16b4c6fff2da457ddc2f34"},
      {64, "ffe054fe7ae0cb6dc65c3af9b61d5209f439851db43d0ba5997337df154668eb"},
      {65, "635361c48bb9eab14198e76ea8ab7f1a41685d6ad62aa9146d301d4f17eb0ae0"},
      {119, "31eba51c313a5c08226adf18d4a359cfdfd8d2e816b13f4af952f7ea6584dcfb"},
  };
  for (const auto& [n, hex] : vectors) {
    EXPECT_EQ(Sha256Hex(std::string(n, 'a')), hex) << n;
    for (int chunk : {1, 7, 64}) {
      Sha256 sha;
      for (int i = 0; i < n; i += chunk) sha.Update(std::string(std::min(chunk, n - i), 'a'));
      EXPECT_EQ(sha.FinishHex(), hex) << n << " in chunks of " << chunk;
    }
  }
}

TEST(Sha256Test, OfAFile) {
  const std::string path = TempPath("digest.bin");
  WriteBytes(path, std::string(200000, 'a'));
  EXPECT_EQ(Sha256OfFile(path), Sha256Hex(std::string(200000, 'a')));
  std::remove(path.c_str());
  EXPECT_THROW(Sha256OfFile(path), FileError);
}

}  // namespace
}  // namespace mpdm
