#include "odil/config/yaml_node.h"

#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <functional>

namespace odil::config {
namespace {

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(YamlNode, ReadsNestedValues) {
  const YamlNode root = YamlNode::Parse("a: {b: 2.5, c: [1, 2, 3]}\nname: x\n", "t.yaml");
  EXPECT_DOUBLE_EQ(root["a"]["b"].AsDouble(), 2.5);
  EXPECT_EQ(root["a"]["c"].AsVector<3>(), Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(root["name"].AsString(), "x");
  EXPECT_DOUBLE_EQ(root.DoubleOr("missing", 4.0), 4.0);
}

TEST(YamlNode, ErrorsNameSourceAndField) {
  const YamlNode root = YamlNode::Parse("gains: {kp: fast}\nv: [1, 2]\n", "cfg.yaml");
  const std::string e1 = ErrorOf([&] { (void)root["gains"]["kp"].AsDouble(); });
  EXPECT_NE(e1.find("cfg.yaml"), std::string::npos) << e1;
  EXPECT_NE(e1.find("gains.kp"), std::string::npos) << e1;
  EXPECT_NE(e1.find("expected a number"), std::string::npos) << e1;
  const std::string e2 = ErrorOf([&] { (void)root["v"].AsVector<3>(); });
  EXPECT_NE(e2.find("list of 3"), std::string::npos) << e2;
  const std::string e3 = ErrorOf([&] { (void)root["gains"]["kd"].AsDouble(); });
  EXPECT_NE(e3.find("gains.kd: missing"), std::string::npos) << e3;
}

// A fuzz finding (issue 25): a demo's camera name with bytes 0xff loaded, and a save and reload
// changed it (yaml-cpp's emitter wrote escapes that read back as U+00FF).
TEST(YamlNode, TextThatIsNotUtf8IsRefusedNamingTheField) {
  const YamlNode root = YamlNode::Parse("camera: {name: \"w\xff\xffrist\"}\n", "demo.yaml");
  try {
    root["camera"]["name"].AsString();
    FAIL() << "non-UTF-8 text was accepted";
  } catch (const ConfigError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("demo.yaml: camera.name"), std::string::npos) << what;
    EXPECT_NE(what.find("expected UTF-8 text: byte 0xff at offset 1 is not UTF-8"),
              std::string::npos)
        << what;
  }
  EXPECT_EQ(YamlNode::Parse("name: caf\xc3\xa9\n", "x.yaml")["name"].AsString(), "caf\xc3\xa9");
}

TEST(YamlNode, UnknownKeysAreRejected) {
  const YamlNode root = YamlNode::Parse("gians: 1\nname: a\n", "c.yaml");
  const std::string e = ErrorOf([&] { root.CheckKeys({"gains", "name"}); });
  EXPECT_NE(e.find("unknown key 'gians'"), std::string::npos) << e;
  EXPECT_NO_THROW(YamlNode::Parse("gains: 1\n", "c.yaml").CheckKeys({"gains", "name"}));
}

TEST(YamlNode, InvalidYamlAndMissingFile) {
  const std::string e = ErrorOf([] { (void)YamlNode::Parse("a: [1, 2\n", "bad.yaml"); });
  EXPECT_NE(e.find("bad.yaml: invalid YAML"), std::string::npos) << e;
  const std::string m = ErrorOf([] { (void)YamlNode::LoadFile("/nonexistent/x.yaml"); });
  EXPECT_NE(m.find("/nonexistent/x.yaml: cannot open"), std::string::npos) << m;
}

// Found by fuzz_task_parser (docs/bad-inputs.md): a list or map used as a key made Keys() throw
// yaml-cpp's TypedBadConversion instead of a ConfigError naming the file.
TEST(YamlNode, ListOrMapAsKeyIsAConfigError) {
  // The last is the fuzzer's input, shortened: a tag "!pose:" turns the map after it into a key.
  for (const char* text :
       {"{[a, b]: 1}\n", "? {a: 1}\n: 2\n", "move: {frame: x, !pose: {xyz: [0, 0, 1]}}\n"}) {
    SCOPED_TRACE(text);
    const YamlNode root = YamlNode::Parse(text, "k.yaml");
    const YamlNode map = root.Has("move") ? root["move"] : root;
    const std::string e = ErrorOf([&] { map.CheckKeys({"frame", "a"}); });
    EXPECT_NE(e.find("k.yaml"), std::string::npos) << e;
    EXPECT_NE(e.find("expected a plain key"), std::string::npos) << e;
    EXPECT_NE(ErrorOf([&] { (void)map.Keys(); }).find("expected a plain key"), std::string::npos);
  }
  // A null key is an ordinary unknown key.
  const std::string e = ErrorOf([] { YamlNode::Parse("? ~\n: 1\n", "k.yaml").CheckKeys({"a"}); });
  EXPECT_NE(e.find("unknown key 'null'"), std::string::npos) << e;
}

// yaml-cpp keeps both entries of a repeated key and lookups see only the first: the second value
// would be ignored without a word.
TEST(YamlNode, RepeatedKeyIsRefusedWithItsLine) {
  const YamlNode root = YamlNode::Parse("a: 1\nb: {c: 2, c: 3}\na: 4\n", "d.yaml");
  const std::string e = ErrorOf([&] { root.CheckKeys({"a", "b"}); });
  EXPECT_NE(e.find("d.yaml: a (line 3): key 'a' appears twice"), std::string::npos) << e;
  const std::string nested = ErrorOf([&] { root["b"].CheckKeys({"c"}); });
  EXPECT_NE(nested.find("b.c (line 2): key 'c' appears twice"), std::string::npos) << nested;
}

// A folder used to read as an empty file ("name: missing required field"), and a device such as
// /dev/zero never ends; both are refused by name before reading.
TEST(YamlNode, LoadFileRefusesFoldersAndDevices) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("odil_yaml_node_test_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  const std::string folder = ErrorOf([&] { (void)YamlNode::LoadFile(dir.string()); });
  EXPECT_NE(folder.find(dir.string() + ": is a folder"), std::string::npos) << folder;
  const std::string device = ErrorOf([] { (void)YamlNode::LoadFile("/dev/zero"); });
  EXPECT_NE(device.find("/dev/zero: not a regular file"), std::string::npos) << device;
  std::ofstream(dir / "ok.yaml") << "a: 1\n";
  EXPECT_EQ(YamlNode::LoadFile((dir / "ok.yaml").string())["a"].AsInt(), 1);
  std::filesystem::remove_all(dir);
}

TEST(YamlNode, RejectsNonFinite) {
  const YamlNode root = YamlNode::Parse("x: .nan\ny: .inf\n", "n.yaml");
  EXPECT_FALSE(ErrorOf([&] { (void)root["x"].AsDouble(); }).empty());
  EXPECT_FALSE(ErrorOf([&] { (void)root["y"].AsDouble(); }).empty());
}

}  // namespace
}  // namespace odil::config

namespace odil::config {
namespace {

TEST(YamlNode, MissingBranchesBehaveAsAbsent) {
  const YamlNode root = YamlNode::Parse("name: x\n", "m.yaml");
  EXPECT_FALSE(root["table"].IsDefined());
  EXPECT_FALSE(root["table"].Has("size"));
  EXPECT_FALSE(root["table"]["size"].IsDefined());
  EXPECT_EQ(root["table"].size(), 0u);
  EXPECT_NO_THROW(root["table"].CheckKeys({"size"}));
  EXPECT_DOUBLE_EQ(root["table"].DoubleOr("size", 2.0), 2.0);
  EXPECT_NE(ErrorOf([&] { (void)root["table"]["size"].AsDouble(); }).find("table.size: missing"),
            std::string::npos);
}

}  // namespace
}  // namespace odil::config
