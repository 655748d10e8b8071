#include "odil/config/yaml_node.h"

#include "odil/config/user_path.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

namespace odil::config {

YamlNode YamlNode::LoadFile(const std::string& path) {
  // A folder opens as an empty stream (every field would then be "missing"), and a device or
  // FIFO such as /dev/zero or /dev/stdin would never end: only regular files are read.
  const PathStatus status = InspectPath(path);
  switch (status.kind) {
    case PathKind::kDirectory:
      throw ConfigError(ShownText(path) + ": is a folder, not a YAML file");
    case PathKind::kOther:
      throw ConfigError(ShownText(path) + ": not a regular file (a device, FIFO or socket?)");
    case PathKind::kUnreadable:
      throw ConfigError(ShownText(path) + ": cannot be inspected: " + status.error);
    case PathKind::kMissing:
    case PathKind::kRegularFile:
      break;  // A missing file is said by the open below.
  }
  std::ifstream in(path);
  if (!in) throw ConfigError(path + ": cannot open file (missing or unreadable)");
  std::stringstream buffer;
  buffer << in.rdbuf();
  return Parse(buffer.str(), path);
}

YamlNode YamlNode::Parse(const std::string& text, const std::string& source) {
  try {
    return YamlNode(YAML::Load(text), source, "");
  } catch (const YAML::Exception& e) {
    std::ostringstream os;
    os << source << ": invalid YAML at line " << e.mark.line + 1 << ", column "
       << e.mark.column + 1 << ": " << e.msg;
    throw ConfigError(os.str());
  }
}

namespace {
// yaml-cpp returns an "invalid" node for a missing key of a const map, and most calls on it
// throw; a fresh undefined node behaves as "absent" everywhere.
YAML::Node ValidOrUndefined(const YAML::Node& node) {
  return node.IsDefined() ? node : YAML::Node(YAML::NodeType::Undefined);
}
}  // namespace

YamlNode::YamlNode(YAML::Node node, std::string source, std::string path)
    : node_(ValidOrUndefined(node)), source_(std::move(source)), path_(std::move(path)) {}

bool YamlNode::Has(const std::string& key) const {
  if (!IsDefined() || !node_.IsMap()) return false;
  const YAML::Node& const_node = node_;
  const YAML::Node child = const_node[key];
  return child.IsDefined() && !child.IsNull();
}

YamlNode YamlNode::operator[](const std::string& key) const {
  const std::string child_path = path_.empty() ? key : path_ + "." + key;
  if (IsDefined() && !node_.IsMap()) Fail("expected a map with key '" + key + "'");
  if (!IsDefined()) return YamlNode(YAML::Node(YAML::NodeType::Undefined), source_, child_path);
  // A const lookup never inserts into the map.
  const YAML::Node& const_node = node_;
  return YamlNode(const_node[key], source_, child_path);
}

YamlNode YamlNode::operator[](std::size_t index) const {
  if (!node_.IsSequence()) Fail("expected a list");
  if (index >= node_.size()) Fail("index " + std::to_string(index) + " out of range");
  return YamlNode(node_[index], source_, path_ + "[" + std::to_string(index) + "]");
}

std::size_t YamlNode::size() const {
  if (!IsDefined()) return 0;
  if (!node_.IsSequence() && !node_.IsMap()) Fail("expected a list or a map");
  return node_.size();
}

std::vector<std::string> YamlNode::Keys() const {
  std::vector<std::string> keys;
  if (!IsDefined()) return keys;
  if (!node_.IsMap()) Fail("expected a map");
  for (const auto& kv : node_) {
    // YAML allows any node as a key ({[a, b]: 1}); no odil file uses one, and as<std::string>
    // would throw yaml-cpp's own exception, not a ConfigError naming the file.
    if (!kv.first.IsScalar() && !kv.first.IsNull()) {
      YamlNode(kv.first, source_, path_).Fail("expected a plain key, got a list or map as a key");
    }
    keys.push_back(kv.first.IsNull() ? "null" : kv.first.Scalar());
  }
  return keys;
}

void YamlNode::RequireDefined() const {
  if (!IsDefined()) Fail("missing required field");
}

double YamlNode::AsDouble() const {
  RequireDefined();
  double value = 0.0;
  if (!node_.IsScalar() || !YAML::convert<double>::decode(node_, value)) {
    Fail("expected a number, got '" + (node_.IsScalar() ? node_.Scalar() : "a list or map") +
         "'");
  }
  if (!std::isfinite(value)) Fail("expected a finite number");
  return value;
}

int YamlNode::AsInt() const {
  RequireDefined();
  int value = 0;
  if (!node_.IsScalar() || !YAML::convert<int>::decode(node_, value)) {
    Fail("expected an integer, got '" + (node_.IsScalar() ? node_.Scalar() : "a list or map") +
         "'");
  }
  return value;
}

bool YamlNode::AsBool() const {
  RequireDefined();
  bool value = false;
  if (!node_.IsScalar() || !YAML::convert<bool>::decode(node_, value)) {
    Fail("expected true or false");
  }
  return value;
}

std::string YamlNode::AsString() const {
  RequireDefined();
  if (!node_.IsScalar()) Fail("expected a string");
  if (const std::string problem = Utf8Problem(node_.Scalar()); !problem.empty()) {
    Fail("expected UTF-8 text: " + problem);
  }
  return node_.Scalar();
}

std::vector<double> YamlNode::AsDoubles() const {
  RequireDefined();
  if (!node_.IsSequence()) Fail("expected a list of numbers");
  std::vector<double> values;
  for (std::size_t i = 0; i < node_.size(); ++i) values.push_back((*this)[i].AsDouble());
  return values;
}

double YamlNode::DoubleOr(const std::string& key, double fallback) const {
  return Has(key) ? (*this)[key].AsDouble() : fallback;
}
int YamlNode::IntOr(const std::string& key, int fallback) const {
  return Has(key) ? (*this)[key].AsInt() : fallback;
}
bool YamlNode::BoolOr(const std::string& key, bool fallback) const {
  return Has(key) ? (*this)[key].AsBool() : fallback;
}
std::string YamlNode::StringOr(const std::string& key, const std::string& fallback) const {
  return Has(key) ? (*this)[key].AsString() : fallback;
}

void YamlNode::CheckKeys(std::initializer_list<const char*> allowed) const {
  CheckKeys(std::vector<std::string>(allowed.begin(), allowed.end()));
}

void YamlNode::CheckKeys(const std::vector<std::string>& allowed) const {
  if (!IsDefined()) return;
  if (!node_.IsMap()) Fail("expected a map");
  const std::vector<std::string> keys = Keys();
  std::set<std::string> seen;
  auto entry = node_.begin();
  for (const std::string& key : keys) {
    // yaml-cpp keeps both entries of a repeated key and a lookup finds the first, so the second
    // value would be silently ignored.
    if (!seen.insert(key).second) {
      YamlNode(entry->first, source_, path_.empty() ? key : path_ + "." + key)
          .Fail("key '" + key + "' appears twice in the same map");
    }
    ++entry;
    if (std::find(allowed.begin(), allowed.end(), key) == allowed.end()) {
      std::string list;
      for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
      (*this)[key].Fail("unknown key '" + key + "' (allowed: " + list + ")");
    }
  }
}

void YamlNode::Fail(const std::string& what) const {
  std::string where = source_;
  if (!path_.empty()) where += ": " + path_;
  if (node_.IsDefined() && node_.Mark().line >= 0) {
    where += " (line " + std::to_string(node_.Mark().line + 1) + ")";
  }
  throw ConfigError(where + ": " + what);
}

}  // namespace odil::config
