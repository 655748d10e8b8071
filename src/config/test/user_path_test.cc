#include "odil/config/user_path.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <fstream>
#include <string>

#include "odil/config/yaml_node.h"

namespace odil::config {
namespace {

namespace fs = std::filesystem;

class UserPathTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("odil_user_path_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
    std::ofstream(dir_ / "file.yaml") << "a: 1\n";
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(UserPathTest, SaysWhatIsAtAPath) {
  EXPECT_EQ(InspectPath(dir_ / "file.yaml").kind, PathKind::kRegularFile);
  EXPECT_EQ(InspectPath(dir_).kind, PathKind::kDirectory);
  EXPECT_EQ(InspectPath(dir_ / "none").kind, PathKind::kMissing);
  EXPECT_EQ(InspectPath("/dev/null").kind, PathKind::kOther);
  EXPECT_TRUE(PathExists(dir_));
  EXPECT_FALSE(PathExists(dir_ / "none"));
  EXPECT_EQ(RegularFileProblem(dir_ / "file.yaml"), "");
  EXPECT_EQ(RegularFileProblem(dir_), "is a folder, not a file");
  EXPECT_EQ(RegularFileProblem(dir_ / "none"), "does not exist");
}

TEST_F(UserPathTest, ANameTooLongIsAnAnswerNotAnException) {
  // The fuzzer's finding (issue 25): a 900-character file name made std::filesystem throw
  // filesystem_error ("File name too long") out of the task parser.
  const fs::path long_name = dir_ / std::string(900, 'x');
  PathStatus status;
  ASSERT_NO_THROW(status = InspectPath(long_name));
  EXPECT_EQ(status.kind, PathKind::kUnreadable);
  EXPECT_NE(status.error.find("too long"), std::string::npos) << status.error;
  EXPECT_FALSE(PathExists(long_name));
  try {
    RequireRegularFile(long_name, "scene file");
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("scene file '"), std::string::npos) << what;
    EXPECT_NE(what.find("cannot be inspected"), std::string::npos) << what;
    EXPECT_NE(what.find("characters)"), std::string::npos) << what;  // Cut, with its length.
    EXPECT_LT(what.size(), 400u) << what;
  }
  // YAML files too.
  EXPECT_THROW((void)YamlNode::LoadFile(long_name.string()), ConfigError);
}

TEST_F(UserPathTest, ALinkLoopIsNamedAsSuch) {
  fs::create_symlink(dir_ / "loop_a", dir_ / "loop_b");
  fs::create_symlink(dir_ / "loop_b", dir_ / "loop_a");
  const PathStatus status = InspectPath(dir_ / "loop_a");
  EXPECT_EQ(status.kind, PathKind::kUnreadable);
  EXPECT_FALSE(status.error.empty());
  EXPECT_THROW(RequireRegularFile(dir_ / "loop_a", "task file"), ConfigError);
}

// Checked against the Unicode standard's table of well-formed byte sequences (Table 3-7).
TEST(Utf8Problem, AcceptsWellFormedUtf8AndNamesTheFirstBadByte) {
  EXPECT_EQ(Utf8Problem(""), "");
  EXPECT_EQ(Utf8Problem("lift_rack"), "");
  EXPECT_EQ(Utf8Problem("caf\xc3\xa9 \xe2\x82\xac \xf0\x9f\xa4\x96 \xf4\x8f\xbf\xbf"), "");
  EXPECT_EQ(Utf8Problem(std::string("a\0b", 3)), "");  // NUL is a character (U+0000).
  EXPECT_EQ(Utf8Problem("w\xff\xffrist"), "byte 0xff at offset 1 is not UTF-8");
  EXPECT_EQ(Utf8Problem("\xc0\xaf"), "byte 0xc0 at offset 0 is not UTF-8");      // Overlong '/'.
  EXPECT_EQ(Utf8Problem("\xe0\x80\xaf"), "byte 0xe0 at offset 0 is not UTF-8");  // Overlong.
  EXPECT_EQ(Utf8Problem("\xed\xa0\x80"), "byte 0xed at offset 0 is not UTF-8");  // Surrogate.
  EXPECT_EQ(Utf8Problem("\xf4\x90\x80\x80"), "byte 0xf4 at offset 0 is not UTF-8");  // > U+10FFFF.
  EXPECT_EQ(Utf8Problem("ab\xc3"), "byte 0xc3 at offset 2 is not UTF-8");            // Cut short.
  EXPECT_EQ(Utf8Problem("\xc3(x"), "byte 0x28 at offset 1 is not UTF-8");  // Bad follower.
  EXPECT_EQ(Utf8Problem("\x80"), "byte 0x80 at offset 0 is not UTF-8");    // Lone follower.
}

}  // namespace
}  // namespace odil::config
