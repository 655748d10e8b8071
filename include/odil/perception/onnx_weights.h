#pragma once
// A minimal reader of ONNX model files, enough to take a network's weights and structure out of
// it: the learned matcher (issue 8, lighterglue.h) runs the network in our own C++ and only needs
// the graph's tensors (initializers and Constant nodes), its node list (op types, input/output
// names, attributes) and the graph's input/output names.
//
// An ONNX file is a protobuf ModelProto (onnx/onnx.proto). Rather than depending on libprotobuf
// and a generated onnx.pb.h, this walks the protobuf wire format directly: every message is a
// sequence of (field number, wire type, value) records, values being varints, 32/64-bit words or
// length-delimited byte ranges (sub-messages, strings, packed arrays). Only the fields below are
// read; everything else is skipped, as protobuf itself does for unknown fields. Field numbers
// (onnx.proto, IR version 3 and later):
//   ModelProto:     ir_version 1, opset_import 8 (OperatorSetIdProto: domain 1, version 2),
//                   graph 7;
//   GraphProto:     node 1, initializer 5, input 11, output 12 (ValueInfoProto: name 1);
//   NodeProto:      input 1, output 2, name 3, op_type 4, attribute 5, domain 7;
//   AttributeProto: name 1, f 2, i 3, s 4, t 5, floats 7, ints 8;
//   TensorProto:    dims 1, data_type 2, float_data 4, int32_data 5, int64_data 7, name 8,
//                   raw_data 9, double_data 10, data_location 14.
// Tensors stored as external data (data_location = EXTERNAL, for models over 2 GB) are refused.

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace odil::perception::onnx {

/// TensorProto.DataType values that are decoded (others keep only their dims and type).
enum DataType : int { kFloat = 1, kInt32 = 6, kInt64 = 7, kDouble = 11 };

struct Tensor {
  std::string name;
  std::vector<std::int64_t> dims;  // Empty for a scalar.
  int data_type = 0;               // TensorProto.DataType.
  // Decoded values (row-major, as stored): float and double tensors in `floats` (double
  // converted), int32 and int64 tensors in `ints`. Both empty for other types.
  std::vector<float> floats;
  std::vector<std::int64_t> ints;

  /// Product of dims (1 for a scalar).
  std::int64_t numel() const;
};

struct Attribute {
  std::string name;
  std::optional<float> f;
  std::optional<std::int64_t> i;
  std::string s;
  std::vector<float> floats;
  std::vector<std::int64_t> ints;
  std::optional<Tensor> t;
};

struct Node {
  std::string name, op_type, domain;
  std::vector<std::string> inputs, outputs;
  std::vector<Attribute> attributes;

  /// The attribute called `name`, or nullptr.
  const Attribute* attribute(std::string_view attribute_name) const;
};

struct Model {
  std::string source;  // File path (or the name given to ParseModel), for error messages.
  std::int64_t ir_version = 0;
  std::map<std::string, std::int64_t> opsets;  // Domain ("" = the default ONNX domain) -> version.
  std::vector<Node> nodes;                     // In graph order (topologically sorted).
  std::map<std::string, Tensor> initializers;  // By name.
  // Outputs of Constant nodes (their `value` tensor), by output name: exporters store small
  // constants either way.
  std::map<std::string, Tensor> constants;
  std::vector<std::string> inputs, outputs;  // Graph input / output names (inputs may include
                                             // initializers in IR < 4 files).

  /// The initializer or Constant-node tensor called `name`, or nullptr.
  const Tensor* FindTensor(std::string_view name) const;
  /// As FindTensor, but throws std::invalid_argument naming the file and the tensor if absent,
  /// not a float tensor, or not of the expected dims (empty `dims` = any shape).
  const Tensor& FloatTensor(std::string_view name,
                            const std::vector<std::int64_t>& dims = {}) const;
};

/// Parses a serialized ModelProto. `source` names it in error messages. Throws
/// std::invalid_argument("<source>: ...") if the bytes are not a well-formed protobuf message,
/// hold no graph, or a tensor's data does not match its dims and type.
Model ParseModel(std::string_view bytes, const std::string& source);

/// Reads and parses an ONNX file. Throws std::invalid_argument naming the path if it cannot be
/// read or is not an ONNX model.
Model LoadModel(const std::string& path);

}  // namespace odil::perception::onnx
