#include "odil/perception/onnx_weights.h"

#include <cmath>
#include <cstring>
#include <limits>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace odil::perception::onnx {
namespace {

// Protobuf wire types.
constexpr int kVarint = 0;
constexpr int kFixed64 = 1;
constexpr int kLengthDelimited = 2;
constexpr int kFixed32 = 5;

// One record of a message: its field number, wire type, and either a varint / fixed value or
// the byte range of a length-delimited payload.
struct Field {
  int number = 0;
  int wire_type = 0;
  std::uint64_t value = 0;  // Varint or fixed32/fixed64 bits.
  std::string_view bytes;   // Length-delimited payload.
};

// Iterates over the records of one message; every read is bounds-checked because the input is
// a user's file.
class Reader {
 public:
  Reader(std::string_view data, const std::string& source, const char* what)
      : data_(data), source_(source), what_(what) {}

  bool Next(Field* field) {
    if (pos_ >= data_.size()) return false;
    const std::uint64_t key = Varint();
    field->number = static_cast<int>(key >> 3);
    field->wire_type = static_cast<int>(key & 7);
    field->bytes = {};
    if (field->number <= 0) Fail("field number 0");
    switch (field->wire_type) {
      case kVarint:
        field->value = Varint();
        break;
      case kFixed64:
        field->value = Fixed(8);
        break;
      case kFixed32:
        field->value = Fixed(4);
        break;
      case kLengthDelimited: {
        const std::uint64_t length = Varint();
        if (length > data_.size() - pos_) Fail("length-delimited field runs past the end");
        field->bytes = data_.substr(pos_, static_cast<std::size_t>(length));
        pos_ += static_cast<std::size_t>(length);
        break;
      }
      default:
        Fail("unsupported wire type " + std::to_string(field->wire_type));
    }
    return true;
  }

  std::uint64_t Varint() {
    std::uint64_t result = 0;
    for (int shift = 0; shift < 64; shift += 7) {
      if (pos_ >= data_.size()) Fail("truncated varint");
      const auto byte = static_cast<unsigned char>(data_[pos_++]);
      result |= static_cast<std::uint64_t>(byte & 0x7f) << shift;
      if (!(byte & 0x80)) return result;
    }
    Fail("varint longer than 10 bytes");
  }

  [[noreturn]] void Fail(const std::string& message) const {
    throw std::invalid_argument(source_ + ": not a valid ONNX model (" + what_ + ": " + message +
                                " at byte " + std::to_string(pos_) + ")");
  }

  bool done() const { return pos_ >= data_.size(); }

 private:
  std::uint64_t Fixed(int size) {
    if (data_.size() - pos_ < static_cast<std::size_t>(size)) Fail("truncated fixed-size field");
    std::uint64_t value = 0;
    std::memcpy(&value, data_.data() + pos_, static_cast<std::size_t>(size));  // Little endian.
    pos_ += static_cast<std::size_t>(size);
    return value;
  }

  std::string_view data_;
  std::size_t pos_ = 0;
  const std::string& source_;
  std::string what_;
};

// Appends a repeated integer field's value(s): protobuf writers may emit a repeated scalar
// either as one varint per record or packed into one length-delimited record.
void AppendInts(const Field& field, const std::string& source, const char* what,
                std::vector<std::int64_t>* out) {
  if (field.wire_type == kVarint) {
    out->push_back(static_cast<std::int64_t>(field.value));
  } else if (field.wire_type == kLengthDelimited) {
    Reader packed(field.bytes, source, what);
    while (!packed.done()) out->push_back(static_cast<std::int64_t>(packed.Varint()));
  } else {
    Reader(field.bytes, source, what)
        .Fail("integer field with wire type " + std::to_string(field.wire_type));
  }
}

float FloatFromBits(std::uint32_t bits) {
  float value;
  std::memcpy(&value, &bits, sizeof(value));
  return value;
}

void AppendFloats(const Field& field, const std::string& source, const char* what,
                  std::vector<float>* out) {
  if (field.wire_type == kFixed32) {
    out->push_back(FloatFromBits(static_cast<std::uint32_t>(field.value)));
  } else if (field.wire_type == kLengthDelimited) {
    if (field.bytes.size() % 4 != 0) {
      Reader(field.bytes, source, what).Fail("packed floats not a multiple of 4 bytes");
    }
    for (std::size_t k = 0; k < field.bytes.size(); k += 4) {
      std::uint32_t bits;
      std::memcpy(&bits, field.bytes.data() + k, 4);
      out->push_back(FloatFromBits(bits));
    }
  } else {
    Reader(field.bytes, source, what)
        .Fail("float field with wire type " + std::to_string(field.wire_type));
  }
}

std::string String(const Field& field, const Reader& reader) {
  if (field.wire_type != kLengthDelimited) reader.Fail("string field is not length-delimited");
  return std::string(field.bytes);
}

// A double weight as the float the network computes with. One beyond float's range would
// become infinity (and the conversion is undefined behaviour), so the file is refused instead.
float DoubleToFloat(double value, const std::string& source, const std::string& tensor_name) {
  constexpr double kMaxFloat = static_cast<double>(std::numeric_limits<float>::max());
  if (std::isfinite(value) && std::abs(value) > kMaxFloat) {
    throw std::invalid_argument(source + ": tensor '" + tensor_name + "' holds the double " +
                                std::to_string(value) + ", beyond the float range");
  }
  return static_cast<float>(value);
}

Tensor ParseTensor(std::string_view bytes, const std::string& source) {
  Reader reader(bytes, source, "TensorProto");
  Tensor tensor;
  std::string_view raw;
  bool has_raw = false;
  std::vector<double> doubles;
  Field field;
  while (reader.Next(&field)) {
    switch (field.number) {
      case 1:
        AppendInts(field, source, "TensorProto.dims", &tensor.dims);
        break;
      case 2:
        tensor.data_type = static_cast<int>(field.value);
        break;
      case 4:
        AppendFloats(field, source, "TensorProto.float_data", &tensor.floats);
        break;
      case 5: {  // int32_data (varints, negative values sign-extended to 64 bits).
        std::vector<std::int64_t> values;
        AppendInts(field, source, "TensorProto.int32_data", &values);
        for (const std::int64_t v : values) tensor.ints.push_back(static_cast<std::int32_t>(v));
        break;
      }
      case 7:
        AppendInts(field, source, "TensorProto.int64_data", &tensor.ints);
        break;
      case 8:
        tensor.name = String(field, reader);
        break;
      case 9:
        if (field.wire_type != kLengthDelimited) reader.Fail("raw_data is not length-delimited");
        raw = field.bytes;
        has_raw = true;
        break;
      case 10:
        if (field.wire_type == kFixed64) {
          double d;
          std::memcpy(&d, &field.value, sizeof(d));
          doubles.push_back(d);
        } else if (field.wire_type == kLengthDelimited && field.bytes.size() % 8 == 0) {
          for (std::size_t k = 0; k < field.bytes.size(); k += 8) {
            double d;
            std::memcpy(&d, field.bytes.data() + k, 8);
            doubles.push_back(d);
          }
        } else {
          reader.Fail("malformed double_data");
        }
        break;
      case 14:
        if (field.value != 0) {
          throw std::invalid_argument(source + ": tensor '" + tensor.name +
                                      "' is stored as external data, which is not supported "
                                      "(expected the weights inside the .onnx file)");
        }
        break;
      default:
        break;  // segment, string_data, doc_string, ...: not needed.
    }
  }
  // The product of the dims, checked as it grows: dims such as [2^40, 2^40] overflowed int64
  // (undefined behaviour; found by fuzz_onnx_weights). A tensor inside a protobuf file holds at
  // most 2 GB, so more than 2^31 elements is a corrupt header whatever the type.
  constexpr std::int64_t kMaxElements = std::int64_t{1} << 31;
  std::int64_t product = 1;
  for (const std::int64_t d : tensor.dims) {
    if (d < 0) reader.Fail("tensor '" + tensor.name + "' has a negative dimension");
    if (d != 0 && product > kMaxElements / d) {
      reader.Fail("tensor '" + tensor.name + "' has dims whose product exceeds 2^31 elements");
    }
    product *= d;
  }
  const std::int64_t n = product;
  auto check_count = [&](std::size_t count) {
    if (static_cast<std::int64_t>(count) != n) {
      throw std::invalid_argument(source + ": tensor '" + tensor.name + "' holds " +
                                  std::to_string(count) + " values but its dims give " +
                                  std::to_string(n));
    }
  };
  if (has_raw && (!tensor.floats.empty() || !tensor.ints.empty() || !doubles.empty())) {
    // The ONNX specification makes them exclusive; decoding both appended one to the other and
    // the tensor loaded with more values than its dims (found by fuzz_onnx_weights).
    reader.Fail("tensor '" + tensor.name + "' has both raw_data and typed data fields");
  }
  if (has_raw) {
    // raw_data is the little-endian row-major array of the element type.
    auto element_size = [&]() -> std::size_t {
      switch (tensor.data_type) {
        case kFloat:
        case kInt32:
          return 4;
        case kInt64:
        case kDouble:
          return 8;
        default:
          return 0;
      }
    }();
    if (element_size != 0) {
      if (raw.size() % element_size != 0) reader.Fail("raw_data size not a multiple of its type");
      check_count(raw.size() / element_size);
      const char* p = raw.data();
      for (std::int64_t k = 0; k < n; ++k, p += element_size) {
        switch (tensor.data_type) {
          case kFloat: {
            float v;
            std::memcpy(&v, p, 4);
            tensor.floats.push_back(v);
            break;
          }
          case kDouble: {
            double v;
            std::memcpy(&v, p, 8);
            tensor.floats.push_back(DoubleToFloat(v, source, tensor.name));
            break;
          }
          case kInt32: {
            std::int32_t v;
            std::memcpy(&v, p, 4);
            tensor.ints.push_back(v);
            break;
          }
          default: {
            std::int64_t v;
            std::memcpy(&v, p, 8);
            tensor.ints.push_back(v);
            break;
          }
        }
      }
    }
  } else {
    for (const double d : doubles) tensor.floats.push_back(DoubleToFloat(d, source, tensor.name));
    if (tensor.data_type == kFloat || tensor.data_type == kDouble)
      check_count(tensor.floats.size());
    if (tensor.data_type == kInt32 || tensor.data_type == kInt64) check_count(tensor.ints.size());
  }
  return tensor;
}

Attribute ParseAttribute(std::string_view bytes, const std::string& source) {
  Reader reader(bytes, source, "AttributeProto");
  Attribute attribute;
  Field field;
  while (reader.Next(&field)) {
    switch (field.number) {
      case 1:
        attribute.name = String(field, reader);
        break;
      case 2:
        if (field.wire_type != kFixed32) reader.Fail("attribute f is not a fixed32");
        attribute.f = FloatFromBits(static_cast<std::uint32_t>(field.value));
        break;
      case 3:
        attribute.i = static_cast<std::int64_t>(field.value);
        break;
      case 4:
        attribute.s = String(field, reader);
        break;
      case 5:
        if (field.wire_type != kLengthDelimited) reader.Fail("attribute t is not a message");
        attribute.t = ParseTensor(field.bytes, source);
        break;
      case 7:
        AppendFloats(field, source, "AttributeProto.floats", &attribute.floats);
        break;
      case 8:
        AppendInts(field, source, "AttributeProto.ints", &attribute.ints);
        break;
      default:
        break;
    }
  }
  return attribute;
}

Node ParseNode(std::string_view bytes, const std::string& source) {
  Reader reader(bytes, source, "NodeProto");
  Node node;
  Field field;
  while (reader.Next(&field)) {
    switch (field.number) {
      case 1:
        node.inputs.push_back(String(field, reader));
        break;
      case 2:
        node.outputs.push_back(String(field, reader));
        break;
      case 3:
        node.name = String(field, reader);
        break;
      case 4:
        node.op_type = String(field, reader);
        break;
      case 5:
        if (field.wire_type != kLengthDelimited) reader.Fail("attribute is not a message");
        node.attributes.push_back(ParseAttribute(field.bytes, source));
        break;
      case 7:
        node.domain = String(field, reader);
        break;
      default:
        break;
    }
  }
  return node;
}

std::string ValueInfoName(std::string_view bytes, const std::string& source) {
  Reader reader(bytes, source, "ValueInfoProto");
  Field field;
  std::string name;
  while (reader.Next(&field)) {
    if (field.number == 1) name = String(field, reader);
  }
  return name;
}

void ParseGraph(std::string_view bytes, Model* model) {
  Reader reader(bytes, model->source, "GraphProto");
  Field field;
  while (reader.Next(&field)) {
    if (field.wire_type != kLengthDelimited) continue;  // No scalar graph fields are read.
    switch (field.number) {
      case 1:
        model->nodes.push_back(ParseNode(field.bytes, model->source));
        break;
      case 5: {
        Tensor tensor = ParseTensor(field.bytes, model->source);
        std::string name = tensor.name;
        model->initializers[name] = std::move(tensor);
        break;
      }
      case 11:
        model->inputs.push_back(ValueInfoName(field.bytes, model->source));
        break;
      case 12:
        model->outputs.push_back(ValueInfoName(field.bytes, model->source));
        break;
      default:
        break;
    }
  }
}

}  // namespace

std::int64_t Tensor::numel() const {
  std::int64_t n = 1;
  for (const std::int64_t d : dims) n *= d;
  return n;
}

const Attribute* Node::attribute(std::string_view attribute_name) const {
  for (const Attribute& a : attributes) {
    if (a.name == attribute_name) return &a;
  }
  return nullptr;
}

const Tensor* Model::FindTensor(std::string_view name) const {
  const std::string key(name);
  if (auto it = initializers.find(key); it != initializers.end()) return &it->second;
  if (auto it = constants.find(key); it != constants.end()) return &it->second;
  return nullptr;
}

const Tensor& Model::FloatTensor(std::string_view name,
                                 const std::vector<std::int64_t>& dims) const {
  const Tensor* tensor = FindTensor(name);
  if (tensor == nullptr) {
    throw std::invalid_argument(source + ": no tensor '" + std::string(name) +
                                "' (not the expected model?)");
  }
  auto dims_string = [](const std::vector<std::int64_t>& d) {
    std::ostringstream os;
    os << '[';
    for (std::size_t k = 0; k < d.size(); ++k) os << (k ? "," : "") << d[k];
    os << ']';
    return os.str();
  };
  if (tensor->data_type != kFloat ||
      static_cast<std::int64_t>(tensor->floats.size()) != tensor->numel()) {
    throw std::invalid_argument(source + ": tensor '" + std::string(name) +
                                "' is not a float32 tensor (data_type " +
                                std::to_string(tensor->data_type) + ")");
  }
  if (!dims.empty() && tensor->dims != dims) {
    throw std::invalid_argument(source + ": tensor '" + std::string(name) + "' has dims " +
                                dims_string(tensor->dims) + ", expected " + dims_string(dims));
  }
  return *tensor;
}

Model ParseModel(std::string_view bytes, const std::string& source) {
  Model model;
  model.source = source;
  Reader reader(bytes, model.source, "ModelProto");
  Field field;
  bool has_graph = false;
  while (reader.Next(&field)) {
    if (field.number == 1 && field.wire_type == kVarint) {
      model.ir_version = static_cast<std::int64_t>(field.value);
    } else if (field.number == 8 && field.wire_type == kLengthDelimited) {
      Reader opset(field.bytes, model.source, "OperatorSetIdProto");
      Field f;
      std::string domain;
      std::int64_t version = 0;
      while (opset.Next(&f)) {
        if (f.number == 1) domain = String(f, opset);
        if (f.number == 2) version = static_cast<std::int64_t>(f.value);
      }
      model.opsets[domain] = version;
    } else if (field.number == 7 && field.wire_type == kLengthDelimited) {
      ParseGraph(field.bytes, &model);
      has_graph = true;
    }
  }
  if (!has_graph || model.nodes.empty()) {
    throw std::invalid_argument(model.source + ": not an ONNX model (no graph with nodes)");
  }
  for (const Node& node : model.nodes) {
    if (node.op_type != "Constant" || node.outputs.size() != 1) continue;
    if (const Attribute* value = node.attribute("value"); value != nullptr && value->t) {
      Tensor tensor = *value->t;
      tensor.name = node.outputs[0];
      model.constants[node.outputs[0]] = std::move(tensor);
    }
  }
  return model;
}

Model LoadModel(const std::string& path) {
  std::ifstream file(path, std::ios::binary);
  if (!file) throw std::invalid_argument(path + ": cannot open the ONNX model file");
  std::ostringstream contents;
  contents << file.rdbuf();
  if (!file && !file.eof()) throw std::invalid_argument(path + ": cannot read the file");
  const std::string bytes = contents.str();
  if (bytes.empty()) throw std::invalid_argument(path + ": empty file, not an ONNX model");
  return ParseModel(bytes, path);
}

}  // namespace odil::perception::onnx
