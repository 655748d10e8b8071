// libFuzzer target for the ONNX weights reader of the learned matcher (`--weights-dir`,
// servo.wrist.features/matcher.weights_dir; docs/learned-matcher.md):
// perception::onnx::ParseModel (src/perception/onnx_weights.cc), our own walk of the protobuf
// wire format. Run it with scripts/fuzz.sh; findings are in docs/bad-inputs.md.
//
// The input is the bytes of one .onnx file. Nothing is written.
//
// The property checked: ParseModel either returns a model or throws exactly
// std::invalid_argument (the type onnx_weights.h documents); any other exception, a crash, a
// sanitizer report (an overflowing dimension product, a double out of float range, a read past
// the end), a leak, a hang or more than the memory limit is a finding. A model that parses must
// keep the reader's promises: every decoded tensor holds as many values as its dims say, and no
// dimension is negative.

#include <cstdint>
#include <exception>
#include <stdexcept>
#include <string>
#include <string_view>
#include <typeinfo>

#include "fuzz_support.h"
#include "odil/perception/onnx_weights.h"

namespace {

namespace onnx = odil::perception::onnx;

constexpr char kTarget[] = "fuzz_onnx_weights";

[[noreturn]] void Finding(const std::string& what) { odil::fuzz::Finding(kTarget, what); }

void CheckTensor(const onnx::Tensor& t, const std::string& where) {
  for (const std::int64_t d : t.dims) {
    if (d < 0) Finding(where + " '" + t.name + "' loaded with a negative dimension");
  }
  const bool floats = t.data_type == onnx::kFloat || t.data_type == onnx::kDouble;
  const bool ints = t.data_type == onnx::kInt32 || t.data_type == onnx::kInt64;
  const std::size_t decoded = floats ? t.floats.size() : ints ? t.ints.size() : 0;
  if ((floats || ints) && (decoded != 0 || t.numel() == 0) &&
      static_cast<std::int64_t>(decoded) != t.numel()) {
    Finding(where + " '" + t.name + "' holds " + std::to_string(decoded) + " values, dims give " +
            std::to_string(t.numel()));
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  onnx::Model model;
  try {
    model = onnx::ParseModel(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz.onnx");
  } catch (const std::exception& e) {
    if (typeid(e) != typeid(std::invalid_argument)) {
      Finding(std::string("ParseModel threw ") + typeid(e).name() +
              " instead of std::invalid_argument: " + e.what());
    }
    if (odil::fuzz::Verbose()) std::fprintf(stderr, "%s: refused: %s\n", kTarget, e.what());
    return 0;
  }
  for (const auto& [name, tensor] : model.initializers) CheckTensor(tensor, "initializer");
  for (const auto& [name, tensor] : model.constants) CheckTensor(tensor, "constant");
  for (const onnx::Node& node : model.nodes) {
    for (const onnx::Attribute& a : node.attributes) {
      if (a.t) CheckTensor(*a.t, "attribute tensor of node '" + node.name + "'");
    }
  }
  if (odil::fuzz::Verbose()) {
    std::fprintf(stderr, "%s: parsed %zu nodes, %zu initializers\n", kTarget, model.nodes.size(),
                 model.initializers.size());
  }
  return 0;
}
