#include "odil/perception/onnx_weights.h"

#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

namespace odil::perception::onnx {
namespace {

// A tiny protobuf writer for building ONNX messages by hand: the test's model is written from
// the field numbers of onnx.proto, independently of the reader under test.
std::string Varint(std::uint64_t v) {
  std::string s;
  do {
    unsigned char b = v & 0x7f;
    v >>= 7;
    if (v) b |= 0x80;
    s.push_back(static_cast<char>(b));
  } while (v);
  return s;
}
std::string Key(int field, int wire) {
  return Varint(static_cast<std::uint64_t>(field) << 3 | wire);
}
std::string VarintField(int field, std::uint64_t v) { return Key(field, 0) + Varint(v); }
std::string BytesField(int field, const std::string& payload) {
  return Key(field, 2) + Varint(payload.size()) + payload;
}
std::string Fixed32Field(int field, float f) {
  std::string s(4, '\0');
  std::memcpy(s.data(), &f, 4);
  return Key(field, 5) + s;
}
template <typename T>
std::string RawBytes(const std::vector<T>& values) {
  std::string s(values.size() * sizeof(T), '\0');
  std::memcpy(s.data(), values.data(), s.size());
  return s;
}

// Float tensor 2x3 in raw_data, dims written unpacked (one varint per record).
std::string RawFloatTensor() {
  return BytesField(8, "w") + VarintField(1, 2) + VarintField(1, 3) + VarintField(2, 1) +
         BytesField(9, RawBytes(std::vector<float>{1, 2, 3, 4, 5, 6.5f}));
}
// Float tensor [2] in packed float_data, dims packed.
std::string PackedFloatTensor() {
  return BytesField(8, "b") + BytesField(1, Varint(2)) + VarintField(2, 1) +
         BytesField(4, RawBytes(std::vector<float>{-1.5f, 0.25f}));
}
// int64 tensor [3] in int64_data (unpacked varints; -1 as its 10-byte two's complement).
std::string Int64Tensor() {
  return BytesField(8, "shape") + VarintField(1, 3) + VarintField(2, 7) + VarintField(7, 1) +
         VarintField(7, static_cast<std::uint64_t>(-1)) + VarintField(7, 96);
}

std::string MakeModel() {
  const std::string node =
      BytesField(1, "x") + BytesField(1, "w") + BytesField(2, "y") + BytesField(3, "mm") +
      BytesField(4, "MatMul") + BytesField(5, BytesField(1, "alpha") + Fixed32Field(2, 0.5f)) +
      BytesField(5, BytesField(1, "perm") + BytesField(8, Varint(0) + Varint(2) + Varint(1)));
  const std::string constant =
      BytesField(2, "c") + BytesField(4, "Constant") +
      BytesField(5, BytesField(1, "value") +
                        BytesField(5, VarintField(2, 1) + Fixed32Field(4, 3.0f)));  // Scalar.
  const std::string graph = BytesField(1, node) + BytesField(1, constant) +
                            BytesField(5, RawFloatTensor()) + BytesField(5, PackedFloatTensor()) +
                            BytesField(5, Int64Tensor()) + BytesField(11, BytesField(1, "x")) +
                            BytesField(12, BytesField(1, "y")) + BytesField(10, "doc (skipped)");
  const std::string opset = BytesField(1, "") + VarintField(2, 17);
  return VarintField(1, 8) + BytesField(2, "test") + BytesField(8, opset) + BytesField(7, graph);
}

TEST(OnnxWeights, ParsesHandWrittenModel) {
  const Model model = ParseModel(MakeModel(), "hand.onnx");
  EXPECT_EQ(model.ir_version, 8);
  ASSERT_EQ(model.opsets.count(""), 1u);
  EXPECT_EQ(model.opsets.at(""), 17);
  ASSERT_EQ(model.nodes.size(), 2u);
  const Node& mm = model.nodes[0];
  EXPECT_EQ(mm.op_type, "MatMul");
  EXPECT_EQ(mm.name, "mm");
  EXPECT_EQ(mm.inputs, (std::vector<std::string>{"x", "w"}));
  EXPECT_EQ(mm.outputs, (std::vector<std::string>{"y"}));
  ASSERT_NE(mm.attribute("alpha"), nullptr);
  EXPECT_FLOAT_EQ(*mm.attribute("alpha")->f, 0.5f);
  EXPECT_EQ(mm.attribute("perm")->ints, (std::vector<std::int64_t>{0, 2, 1}));
  EXPECT_EQ(mm.attribute("missing"), nullptr);
  EXPECT_EQ(model.inputs, (std::vector<std::string>{"x"}));
  EXPECT_EQ(model.outputs, (std::vector<std::string>{"y"}));

  const Tensor& w = model.FloatTensor("w", {2, 3});
  EXPECT_EQ(w.floats, (std::vector<float>{1, 2, 3, 4, 5, 6.5f}));
  EXPECT_EQ(model.FloatTensor("b").floats, (std::vector<float>{-1.5f, 0.25f}));
  const Tensor* shape = model.FindTensor("shape");
  ASSERT_NE(shape, nullptr);
  EXPECT_EQ(shape->ints, (std::vector<std::int64_t>{1, -1, 96}));
  // The Constant node's value is reachable under its output's name.
  const Tensor& c = model.FloatTensor("c");
  EXPECT_TRUE(c.dims.empty());
  EXPECT_EQ(c.numel(), 1);
  EXPECT_EQ(c.floats, (std::vector<float>{3.0f}));
}

TEST(OnnxWeights, ErrorsNameTheFileAndTensor) {
  const Model model = ParseModel(MakeModel(), "hand.onnx");
  try {
    (void)model.FloatTensor("w", {3, 2});
    FAIL() << "wrong dims accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("hand.onnx: tensor 'w' has dims [2,3], expected [3,2]"),
              std::string::npos)
        << e.what();
  }
  EXPECT_THROW((void)model.FloatTensor("shape"), std::invalid_argument);  // int64, not float.
  EXPECT_THROW((void)model.FloatTensor("nope"), std::invalid_argument);
}

TEST(OnnxWeights, RejectsMalformedBytes) {
  const std::string good = MakeModel();
  // Every truncation of the file is either rejected or (when cut between top-level fields
  // before the graph) has no graph; none may crash or read out of bounds.
  for (std::size_t n = 0; n < good.size(); n += 7) {
    EXPECT_THROW((void)ParseModel(std::string_view(good).substr(0, n), "cut.onnx"),
                 std::invalid_argument)
        << "prefix of " << n << " bytes";
  }
  EXPECT_THROW((void)ParseModel("\x89PNG\r\n\x1a\n garbage", "image.png"), std::invalid_argument);
  // A tensor whose data does not match its dims.
  const std::string bad_tensor = BytesField(8, "t") + VarintField(1, 4) + VarintField(2, 1) +
                                 BytesField(9, RawBytes(std::vector<float>{1, 2, 3}));
  const std::string node = BytesField(4, "Relu");
  const std::string model = BytesField(7, BytesField(1, node) + BytesField(5, bad_tensor));
  try {
    (void)ParseModel(model, "bad.onnx");
    FAIL() << "mismatched tensor accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("bad.onnx: tensor 't' holds 3 values"), std::string::npos)
        << e.what();
  }
}

// Found by fuzz_onnx_weights and its seeds: dims whose product overflows int64 (undefined
// behaviour, caught by UBSan), raw and typed data in one tensor, and a double weight beyond
// float's range (it became infinity). All are corrupt files, refused naming the tensor.
TEST(OnnxWeights, RefusesOverflowingDimsMixedDataAndDoublesBeyondFloat) {
  auto model_with = [](const std::string& tensor) {
    return BytesField(7, BytesField(1, BytesField(4, "Relu")) + BytesField(5, tensor));
  };
  auto message = [](const std::string& bytes) -> std::string {
    try {
      (void)ParseModel(bytes, "bad.onnx");
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "accepted";
  };
  const std::uint64_t two_to_40 = std::uint64_t{1} << 40;
  const std::string huge = BytesField(8, "w") + VarintField(1, two_to_40) +
                           VarintField(1, two_to_40) + VarintField(2, 1) +
                           BytesField(9, RawBytes(std::vector<float>{1}));
  EXPECT_NE(message(model_with(huge)).find("tensor 'w' has dims whose product exceeds 2^31"),
            std::string::npos)
      << message(model_with(huge));
  // 2^31 elements exactly is allowed by the dims check (and then fails the count check).
  const std::string at_limit = BytesField(8, "w") + VarintField(1, std::uint64_t{1} << 31) +
                               VarintField(2, 1) + BytesField(9, RawBytes(std::vector<float>{1}));
  EXPECT_NE(message(model_with(at_limit)).find("holds 1 values but its dims give 2147483648"),
            std::string::npos)
      << message(model_with(at_limit));
  for (const bool raw : {true, false}) {
    const std::string doubles = RawBytes(std::vector<double>{1.5, 1e300});
    const std::string tensor = BytesField(8, "d") + VarintField(1, 2) + VarintField(2, 11) +
                               (raw ? BytesField(9, doubles) : BytesField(10, doubles));
    EXPECT_NE(message(model_with(tensor)).find("tensor 'd' holds the double 1"), std::string::npos)
        << message(model_with(tensor));
    EXPECT_NE(message(model_with(tensor)).find("beyond the float range"), std::string::npos);
  }
  // raw_data and float_data in one tensor used to be decoded one after the other, and the
  // tensor loaded with more values than its dims (found by fuzz_onnx_weights).
  const std::string both = BytesField(8, "s") + VarintField(2, 1) +
                           BytesField(4, RawBytes(std::vector<float>{1})) +
                           BytesField(9, RawBytes(std::vector<float>{2}));
  EXPECT_NE(message(model_with(both)).find("tensor 's' has both raw_data and typed data fields"),
            std::string::npos)
      << message(model_with(both));
  // Within range, a double tensor still loads as floats.
  const std::string fine = BytesField(8, "d") + VarintField(1, 2) + VarintField(2, 11) +
                           BytesField(10, RawBytes(std::vector<double>{1.5, -3e38}));
  EXPECT_EQ(message(model_with(fine)), "accepted");
}

TEST(OnnxWeights, LoadModelNamesMissingFile) {
  const std::string path = (std::filesystem::temp_directory_path() / "odil_no_such.onnx").string();
  try {
    (void)LoadModel(path);
    FAIL() << "missing file accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
  const std::string file =
      (std::filesystem::temp_directory_path() / "odil_onnx_weights_test.onnx").string();
  {
    std::ofstream out(file, std::ios::binary);
    const std::string bytes = MakeModel();
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  }
  EXPECT_EQ(LoadModel(file).nodes.size(), 2u);
  std::filesystem::remove(file);
}

}  // namespace
}  // namespace odil::perception::onnx
