#include "odil/config/output_dir.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <fstream>

#include "odil/config/yaml_node.h"

namespace odil::config {
namespace {

namespace fs = std::filesystem;

class OutputDirTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() / ("odil_output_dir_test_" + std::to_string(getpid()));
    fs::remove_all(root_);
    fs::create_directories(root_);
  }
  void TearDown() override { fs::remove_all(root_); }
  static void Touch(const fs::path& p, const std::string& text) { std::ofstream(p) << text; }
  fs::path root_;
};

TEST_F(OutputDirTest, CommitMovesResultsIntoPlace) {
  const fs::path target = root_ / "out";
  {
    OutputDir out(target, false);
    Touch(out.Path("a.txt"), "hello");
    EXPECT_FALSE(fs::exists(target));  // Nothing visible before Commit.
    out.Commit();
  }
  EXPECT_TRUE(fs::exists(target / "a.txt"));
  EXPECT_EQ(std::distance(fs::directory_iterator(root_), fs::directory_iterator()), 1);
}

TEST_F(OutputDirTest, RefusesNonEmptyFolderWithoutForce) {
  const fs::path target = root_ / "out";
  fs::create_directories(target);
  Touch(target / "mine.txt", "user data");
  try {
    OutputDir out(target, false);
    FAIL() << "expected a refusal";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("--force"), std::string::npos) << e.what();
  }
  std::ifstream in(target / "mine.txt");
  std::string text;
  std::getline(in, text);
  EXPECT_EQ(text, "user data");
}

TEST_F(OutputDirTest, FailureLeavesTargetUntouched) {
  const fs::path target = root_ / "out";
  fs::create_directories(target);
  Touch(target / "old.txt", "previous run");
  {
    OutputDir out(target, true);
    Touch(out.Path("new.txt"), "partial");
    // No Commit: as if the command failed.
  }
  EXPECT_TRUE(fs::exists(target / "old.txt"));
  EXPECT_FALSE(fs::exists(target / "new.txt"));
  EXPECT_EQ(std::distance(fs::directory_iterator(root_), fs::directory_iterator()), 1);
}

// A command killed outright (SIGKILL) leaves its hidden staging folder; the next command that
// holds the folder's lock removes it, and only the target's own (issue 23).
TEST_F(OutputDirTest, StagingLeftByAKilledCommandIsRemovedByTheNext) {
  const fs::path target = root_ / "out";
  const fs::path stale = root_ / ".out.partial-999999";
  const fs::path other = root_ / ".other.partial-999999";
  fs::create_directories(stale);
  fs::create_directories(other);
  Touch(stale / "result.json", "{\"complete\": fa");
  {
    OutputDir out(target, false);
    EXPECT_FALSE(fs::exists(stale));
    EXPECT_TRUE(fs::exists(other));  // Another folder's: not ours to remove.
    Touch(out.Path("a.txt"), "hello");
    out.Commit();
  }
  EXPECT_TRUE(fs::exists(target / "a.txt"));
}

TEST_F(OutputDirTest, ForceReplacesOnCommit) {
  const fs::path target = root_ / "out";
  fs::create_directories(target);
  Touch(target / "old.txt", "previous run");
  OutputDir out(target, true);
  Touch(out.Path("new.txt"), "x");
  out.Commit();
  EXPECT_FALSE(fs::exists(target / "old.txt"));
  EXPECT_TRUE(fs::exists(target / "new.txt"));
}

TEST_F(OutputDirTest, RefusesAFile) {
  Touch(root_ / "file", "x");
  EXPECT_THROW(OutputDir(root_ / "file", true), ConfigError);
}

// Issue 23: `odil run --demo D --out D --force` deleted the demo it had read, and `--out X
// --force` with the demo at X/demo deleted the demo and the user's other files in X.
TEST_F(OutputDirTest, ForceNeverReplacesAFolderThatHoldsOrLiesInsideAnInput) {
  const fs::path x = root_ / "x";
  fs::create_directories(x / "demo");
  Touch(x / "demo" / "demo.yaml", "demo");
  Touch(x / "notes.txt", "the user's");
  auto message = [](const fs::path& target, const std::vector<fs::path>& inputs) {
    try {
      OutputDir out(target, /*force=*/true, inputs);
      return std::string();
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
  };
  // The output is the input itself, holds it, or lies inside it; also through `..` and a link.
  EXPECT_NE(message(x / "demo", {x / "demo"}).find("holds this command's input"),
            std::string::npos);
  EXPECT_NE(message(x, {x / "demo"}).find("holds this command's input"), std::string::npos);
  fs::create_directories(x / "demo" / "old_run");
  Touch(x / "demo" / "old_run" / "r.json", "{}");
  EXPECT_NE(message(x / "demo" / "old_run", {x / "demo"}).find("lies inside"), std::string::npos);
  EXPECT_NE(message(x / "demo" / ".." / "demo", {x / "demo"}).find("holds"), std::string::npos);
  fs::create_directory_symlink(x, root_ / "link_to_x");
  EXPECT_NE(message(root_ / "link_to_x", {x / "demo" / "demo.yaml"}).find("holds"),
            std::string::npos);
  // Nothing was touched, and no lock or staging folder is left beside.
  EXPECT_TRUE(fs::exists(x / "demo" / "demo.yaml"));
  EXPECT_TRUE(fs::exists(x / "notes.txt"));
  EXPECT_TRUE(fs::exists(x / "demo" / "old_run" / "r.json"));
  EXPECT_FALSE(fs::exists(root_ / ".x.lock"));
  // A sibling folder is not an input's: --force replaces it as before.
  fs::create_directories(root_ / "y");
  Touch(root_ / "y" / "old.txt", "old");
  EXPECT_EQ(message(root_ / "y", {x / "demo"}), "");
}

TEST_F(OutputDirTest, OneCommandPerOutputFolderAtATime) {
  // Issue 23: two `odil run --out R` started together both printed success; R held only one.
  const fs::path target = root_ / "r";
  {
    OutputDir first(target, false);
    try {
      OutputDir second(target, false);
      FAIL() << "a second writer of the same folder was let in";
    } catch (const ConfigError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("another odil command"), std::string::npos) << what;
      EXPECT_NE(what.find("process " + std::to_string(getpid())), std::string::npos) << what;
    }
    // Another folder beside it is free.
    OutputDir other(root_ / "s", false);
    Touch(first.Path("a.txt"), "first");
    first.Commit();
  }
  EXPECT_TRUE(fs::exists(target / "a.txt"));
  EXPECT_FALSE(fs::exists(root_ / ".r.lock"));  // Released and removed with the OutputDir.
  // Free again once the first is gone.
  EXPECT_NO_THROW(OutputDir(target, true));
}

}  // namespace
TEST_F(OutputDirTest, AFolderLockKeepsOutputDirsOut) {
  // `bench tasks` locks its folder with a FolderLock (it resumes in place, without staging);
  // an OutputDir into that folder (a tasks-merge) must be refused while the lock is held.
  const fs::path target = root_ / "bench";
  {
    const FolderLock lock(target, "bench");
    EXPECT_TRUE(fs::exists(root_ / ".bench.lock"));
    EXPECT_THROW(OutputDir(target, true), ConfigError);
    EXPECT_THROW(FolderLock(target, "bench"), ConfigError);
  }
  EXPECT_FALSE(fs::exists(root_ / ".bench.lock"));
  EXPECT_NO_THROW(OutputDir(target, true));
}

TEST_F(OutputDirTest, InputOverlapNamesTheInputAndHowItOverlaps) {
  fs::create_directories(root_ / "x" / "demo");
  EXPECT_EQ(InputOverlap(root_ / "x", {"", root_ / "y.yaml", root_ / "x" / "demo"}),
            "holds this command's input " + (root_ / "x" / "demo").string());
  EXPECT_EQ(InputOverlap(root_ / "x" / "demo" / "run", {root_ / "x"}),
            "lies inside this command's input " + root_.string() + "/x");
  // A name that only shares a prefix is not inside: x2 is not in x.
  EXPECT_EQ(InputOverlap(root_ / "x2", {root_ / "x"}), "");
  EXPECT_EQ(InputOverlap(root_ / "x", {}), "");
}

}  // namespace odil::config
