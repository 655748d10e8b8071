// Task files: the built-in tasks load as documented, and a broken file names the field.

#include "odil/tasks/task_spec.h"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "odil/config/yaml_node.h"
#include "odil/robot/description.h"

namespace odil::tasks {
namespace {

std::string BuiltinPath(const std::string& name) {
  return robot::AssetDir() + "/tasks/" + name + ".yaml";
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(TaskSpec, BuiltinTasksAreListed) {
  const std::vector<std::string> names = BuiltinTaskNames();
  EXPECT_NE(std::find(names.begin(), names.end(), "lift_rack"), names.end());
  EXPECT_NE(std::find(names.begin(), names.end(), "insert_pencil"), names.end());
}

TEST(TaskSpec, LiftRackIsActActWithTheRackAsTaskObject) {
  const TaskSpec t = LoadTask("lift_rack");
  EXPECT_EQ(t.name, "lift_rack");
  EXPECT_EQ(t.paradigm, coordination::Paradigm::kActAct);
  EXPECT_EQ(t.servo_arm, robot::Arm::kRight);
  EXPECT_EQ(t.task_object, "rack");
  ASSERT_EQ(t.scene.objects.size(), 1u);  // The base scene's box and mug are dropped.
  EXPECT_TRUE(t.scene.objects[0].task_object);
  EXPECT_FALSE(t.tolerance.empty());
  ASSERT_EQ(t.script.size(), 4u);
  // Both arms act from the first phase; the lift moves both, relative, by the same 12 cm.
  for (int a = 0; a < robot::kNumArms; ++a) {
    ASSERT_TRUE(t.script[0].arms[a].has_value());
    EXPECT_EQ(t.script[0].arms[a]->primitive, PrimitiveLabel::kAct);
    const auto& lift = t.script[3].arms[a];
    ASSERT_TRUE(lift && lift->move);
    EXPECT_EQ(lift->move->frame, TargetFrame::kRelative);
    EXPECT_NEAR(lift->move->X_FE.translation().z(), 0.12, 1e-12);
  }
  EXPECT_NEAR(t.randomization.yaw_range_rad, 60.0 * M_PI / 180.0, 1e-12);
  ASSERT_EQ(t.success.all.size(), 2u);
  EXPECT_EQ(t.success.all[0].kind, ConditionKind::kAbove);
  EXPECT_EQ(t.success.all[1].kind, ConditionKind::kUpright);
  // Lifted and kept level relative to how it lay (it starts tilted on a 6-DoF+ support).
  EXPECT_TRUE(t.success.all[0].from_start);
  EXPECT_TRUE(t.success.all[1].from_start);
  EXPECT_NEAR(t.success.hold_s, 1.0, 1e-12);
}

TEST(TaskSpec, InsertPencilIsStabilizeActWithAnInitialGrasp) {
  const TaskSpec t = LoadTask(BuiltinPath("insert_pencil"));  // By path as well as by name.
  EXPECT_EQ(t.paradigm, coordination::Paradigm::kStabilizeAct);
  EXPECT_EQ(t.task_object, "sharpener");
  ASSERT_EQ(t.initial_grasps.size(), 1u);
  EXPECT_EQ(t.initial_grasps[0].arm, robot::Arm::kRight);
  EXPECT_EQ(t.initial_grasps[0].object, "pencil");
  ASSERT_TRUE(t.script[0].arms[robot::Index(robot::Arm::kLeft)].has_value());
  EXPECT_EQ(t.script[0].arms[robot::Index(robot::Arm::kLeft)]->primitive,
            PrimitiveLabel::kStabilize);
  // rpy_deg [180, 0, -90]: the approach axis E z points down.
  const Eigen::Vector3d z_OE = t.X_OB.rotation() * Eigen::Vector3d::UnitZ();
  EXPECT_NEAR(z_OE.z(), -1.0, 1e-12);
  EXPECT_EQ(t.success.all[0].kind, ConditionKind::kInside);
  EXPECT_EQ(t.success.all[0].region_object, "sharpener");
}

TEST(TaskSpec, UnknownTaskListsTheBuiltins) {
  try {
    LoadTask("no_such_task");
    FAIL() << "expected a ConfigError";
  } catch (const config::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("lift_rack"), std::string::npos) << e.what();
  }
}

// Each broken variant of lift_rack.yaml must fail naming its field (dotted path) and why.
struct BrokenCase {
  const char* what;
  std::string from, to;               // Text replaced in the built-in file.
  std::vector<std::string> expected;  // Substrings of the message.
};

TEST(TaskSpec, YamlErrorsNameTheField) {
  const std::string path = BuiltinPath("lift_rack");
  const std::string good = ReadFile(path);
  ASSERT_NO_THROW(ParseTask(good, path));
  const std::vector<BrokenCase> cases = {
      {"misspelt arm key",
       "  - name: descend\n    left:",
       "  - name: descend\n    lfet:",
       {"script[1].lfet", "unknown key 'lfet'"}},
      {"unknown object in a move",
       "  - name: descend\n    left:  {move: {object: rack",
       "  - name: descend\n    left:  {move: {object: pot",
       {"script[1].left.move.object", "unknown object 'pot'"}},
      {"bad primitive",
       "left:  {primitive: act,",
       "left:  {primitive: actt,",
       {"script[0].left.primitive", "actt"}},
      {"stabilize in act-act",
       "left:  {primitive: act,",
       "left:  {primitive: stabilize,",
       {"script", "not allowed in the act-act paradigm"}},
      {"opening beyond the gripper",
       "opening: 0.034, force: 15}}\n    right",
       "opening: 0.09, force: 15}}\n    right",
       {"script[0].left.gripper.opening", "expected a number in [0, 0.05]"}},
      {"unknown condition",
       "{upright: {object: rack, max_tilt_deg: 8,",
       "{level: {object: rack, max_tilt_deg: 8,",
       {"success.all[1].level", "unknown condition"}},
      {"missing height",
       "{above: {object: rack, height: 0.08,",
       "{above: {object: rack,",
       {"success.all[0].above.height", "missing required field"}},
      {"relative to what",
       "height: 0.08, relative_to: start}}",
       "height: 0.08, relative_to: table}}",
       {"success.all[0].above.relative_to", "expected world or start, got 'table'"}},
      {"paradigm", "paradigm: act-act", "paradigm: act-and-act", {"paradigm", "act-and-act"}},
      {"object file",
       "file: objects/rack.yaml",
       "file: objects/no_rack.yaml",
       {"scene.objects[0].file"}},
      {"print",
       "file: objects/rack.yaml",
       "file: objects/rack.yaml, print: plain",
       {"scene.objects[0].print", "expected as_designed or none"}},
      // Read as an empty file before YamlNode::LoadFile refused folders (docs/bad-inputs.md).
      {"object file is a folder",
       "file: objects/rack.yaml",
       "file: objects",
       {"scene.objects[0].file", "is a folder, not a YAML file"}},
      // Issue 25's fuzz finding: a 900-character base made std::filesystem throw
      // filesystem_error ("File name too long") past the parser's ConfigError contract.
      {"scene.base too long for a file name",
       "base: default",
       "base: " + std::string(900, 'x'),
       {"scene.base", "unknown scene 'xxxx", "(900 characters)"}},
      {"scene.base as a path too long for a file name",
       "base: default",
       "base: " + std::string(900, 'x') + ".yaml",
       {"scene.base", "cannot be inspected", "too long"}},
      {"bad frame",
       "move: {frame: relative,",
       "move: {frame: world,",
       {"script[3].left.move.frame"}},
      {"both rpy forms",
       "pose: {xyz: [0.0, -0.16, 0.20], rpy_deg: [180, 0, -90]}",
       "pose: {xyz: [0.0, -0.16, 0.20], rpy: [3.1, 0, 0], rpy_deg: [180, 0, -90]}",
       {"bottleneck.pose", "not both"}},
  };
  for (const BrokenCase& c : cases) {
    SCOPED_TRACE(c.what);
    const size_t at = good.find(c.from);
    ASSERT_NE(at, std::string::npos) << "the test's pattern is not in the file: " << c.from;
    std::string bad = good;
    bad.replace(at, c.from.size(), c.to);
    try {
      ParseTask(bad, path);
      ADD_FAILURE() << "no error";
    } catch (const config::ConfigError& e) {
      const std::string message = e.what();
      EXPECT_NE(message.find(path), std::string::npos) << message;
      for (const std::string& s : c.expected) {
        EXPECT_NE(message.find(s), std::string::npos) << "'" << s << "' not in: " << message;
      }
    }
  }
}

// `print: none` (issue 21): the object is plain; the default is the object file's print.
TEST(TaskSpec, PrintNoneMakesAnObjectPlain) {
  const std::string path = BuiltinPath("lift_rack");
  const std::string good = ReadFile(path);
  const TaskSpec printed = ParseTask(good, path);
  for (const sim::ObjectInstance& o : printed.scene.objects) EXPECT_FALSE(o.plain) << o.name;
  std::string text = good;
  const std::string from = "file: objects/rack.yaml";
  ASSERT_NE(text.find(from), std::string::npos);
  text.replace(text.find(from), from.size(), from + ", print: none");
  const TaskSpec plain = ParseTask(text, path);
  EXPECT_TRUE(plain.scene.objects[*plain.scene.FindObject("rack")].plain);
  text.replace(text.find("print: none"), 11, "print: as_designed");
  EXPECT_FALSE(ParseTask(text, path).scene.objects[*plain.scene.FindObject("rack")].plain);
}

}  // namespace
// `holds:` (issue 23): by default every initial grasp is watched; a list chooses; only objects
// in a hand from the start can be held, each once, with a slip bound in (0, 0.3] m.
TEST(TaskSpec, HoldsDefaultToTheInitialGraspsAndAreChecked) {
  const std::string path = BuiltinPath("insert_pencil");
  const std::string good = ReadFile(path);
  const TaskSpec t = ParseTask(good, path);
  ASSERT_EQ(t.holds.size(), 1u);
  EXPECT_EQ(t.holds[0].arm, robot::Arm::kRight);
  EXPECT_EQ(t.holds[0].object, "pencil");
  EXPECT_DOUBLE_EQ(t.holds[0].max_slip_m, 0.03);
  EXPECT_TRUE(LoadTask("lift_rack").holds.empty());  // Nothing in a hand at the start.

  const std::string anchor = "\nscript:\n";
  ASSERT_NE(good.find(anchor), std::string::npos);
  const auto with = [&](const std::string& holds) {
    std::string text = good;
    text.replace(text.find(anchor), anchor.size(), "\n" + holds + "\nscript:\n");
    return ParseTask(text, path);
  };
  EXPECT_TRUE(with("holds: []").holds.empty());
  const TaskSpec explicit_hold = with("holds: [{arm: right, object: pencil, max_slip: 0.01}]");
  ASSERT_EQ(explicit_hold.holds.size(), 1u);
  EXPECT_DOUBLE_EQ(explicit_hold.holds[0].max_slip_m, 0.01);
  const std::vector<std::pair<std::string, std::vector<std::string>>> bad = {
      {"holds: [{arm: left, object: pencil}]",
       {"holds[0].object", "'pencil' is not in the left gripper at the start"}},
      {"holds: [{arm: right, object: sharpener}]", {"holds[0].object", "initial_grasps"}},
      {"holds: [{arm: right, object: pen}]", {"holds[0].object", "unknown object 'pen'"}},
      {"holds: [{arm: right, object: pencil}, {arm: right, object: pencil}]",
       {"holds[1].object", "held twice"}},
      {"holds: [{arm: right, object: pencil, max_slip: 0}]", {"holds[0].max_slip", "(0, 0.3]"}},
      {"holds: [{arm: right, object: pencil, slip: 0.01}]", {"holds[0].slip", "unknown key"}},
      {"holds: {arm: right, object: pencil}", {"holds", "expected a list"}},
  };
  for (const auto& [holds, expected] : bad) {
    SCOPED_TRACE(holds);
    try {
      with(holds);
      ADD_FAILURE() << "no error";
    } catch (const config::ConfigError& e) {
      for (const std::string& part : expected) {
        EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
      }
    }
  }
}

}  // namespace odil::tasks
