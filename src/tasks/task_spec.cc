#include "odil/tasks/task_spec.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <set>
#include <sstream>

#include "odil/config/user_path.h"
#include "odil/config/yaml_node.h"
#include "odil/robot/description.h"

namespace odil::tasks {

namespace fs = std::filesystem;
using config::ConfigError;
using config::YamlNode;
using geometry::Pose;

const char* ToString(ConditionKind kind) {
  switch (kind) {
    case ConditionKind::kAbove:
      return "above";
    case ConditionKind::kUpright:
      return "upright";
    case ConditionKind::kInside:
      return "inside";
    case ConditionKind::kNear:
      return "near";
    case ConditionKind::kApart:
      return "apart";
  }
  return "?";
}

namespace {

constexpr double kDegToRad = M_PI / 180.0;

// Resolves a path written in a task file: relative to that file's folder, else to the assets.
std::string Resolve(const std::string& path, const std::string& relative_to_file) {
  const fs::path p(path);
  if (p.is_absolute()) return p.string();
  const fs::path beside = fs::path(relative_to_file).parent_path() / p;
  if (config::PathExists(beside)) return beside.string();
  const fs::path in_assets = fs::path(robot::AssetDir()) / p;
  if (config::PathExists(in_assets)) return in_assets.string();
  return beside.string();  // Fails later with this name in the message.
}

// {xyz: [x, y, z], rpy: [r, p, y]} (rad) or {xyz, rpy_deg}; fixed-axis roll-pitch-yaw.
Pose ReadPose(const YamlNode& node) {
  if (!node.IsDefined()) node.Fail("missing required pose {xyz: [...], rpy|rpy_deg: [...]}");
  node.CheckKeys({"xyz", "rpy", "rpy_deg"});
  if (node.Has("rpy") && node.Has("rpy_deg")) node.Fail("give rpy (rad) or rpy_deg, not both");
  Eigen::Vector3d rpy = Eigen::Vector3d::Zero();
  if (node.Has("rpy")) rpy = node["rpy"].AsVector<3>();
  if (node.Has("rpy_deg")) rpy = node["rpy_deg"].AsVector<3>() * kDegToRad;
  const Eigen::Vector3d xyz = node.Has("xyz") ? node["xyz"].AsVector<3>() : Eigen::Vector3d::Zero();
  return robot::PoseFromXyzRpy(xyz, rpy);
}

// A bound for a message: "0.05", not std::to_string's "0.050000".
std::string BoundText(double bound) {
  std::ostringstream os;
  os << bound;
  return os.str();
}

double Positive(const YamlNode& node, const std::string& key, double fallback, double max_value) {
  const double v = node.DoubleOr(key, fallback);
  if (!(v > 0.0 && v <= max_value)) {
    node[key].Fail("expected a number in (0, " + BoundText(max_value) + "]");
  }
  return v;
}

double NonNegative(const YamlNode& node, const std::string& key, double fallback,
                   double max_value) {
  const double v = node.DoubleOr(key, fallback);
  if (!(v >= 0.0 && v <= max_value)) {
    node[key].Fail("expected a number in [0, " + BoundText(max_value) + "]");
  }
  return v;
}

robot::Arm ReadArm(const YamlNode& node) {
  try {
    return robot::ArmFromString(node.AsString());
  } catch (const std::invalid_argument& e) {
    node.Fail(e.what());
  }
}

struct Parser {
  std::string source;
  std::set<std::string> object_names;

  void RequireObject(const YamlNode& node) const {
    const std::string name = node.AsString();
    if (!object_names.count(name)) {
      std::string known;
      for (const auto& n : object_names) known += (known.empty() ? "" : ", ") + n;
      node.Fail("unknown object '" + name + "' (the task's objects: " + known + ")");
    }
  }

  ObjectPoint ReadPoint(const YamlNode& node) const {
    node.CheckKeys({"object", "point"});
    RequireObject(node["object"]);
    ObjectPoint p;
    p.object = node["object"].AsString();
    if (node.Has("point")) p.p_OQ = node["point"].AsVector<3>();
    return p;
  }

  MoveSpec ReadMove(const YamlNode& node) const {
    node.CheckKeys({"frame", "object", "pose", "linear", "speed", "angular_speed"});
    MoveSpec m;
    const std::string frame = node.StringOr("frame", node.Has("object") ? "object" : "");
    if (frame == "object" || frame == "object_now") {
      m.frame = frame == "object" ? TargetFrame::kObject : TargetFrame::kObjectNow;
      if (!node.Has("object")) node["object"].Fail("missing required field (frame: " + frame + ")");
      RequireObject(node["object"]);
      m.object = node["object"].AsString();
    } else if (frame == "robot" || frame == "relative") {
      m.frame = frame == "robot" ? TargetFrame::kRobot : TargetFrame::kRelative;
      if (node.Has("object")) node["object"].Fail("only frame: object / object_now take an object");
    } else {
      node["frame"].Fail("expected object, object_now, robot or relative (or an object: field)");
    }
    m.X_FE = ReadPose(node["pose"]);
    m.linear = node.BoolOr("linear", true);
    m.speed_m_s = Positive(node, "speed", m.speed_m_s, 1.0);
    m.angular_speed_rad_s = Positive(node, "angular_speed", m.angular_speed_rad_s, 3.0);
    return m;
  }

  GripperCommand ReadGripper(const YamlNode& node) const {
    node.CheckKeys({"opening", "force"});
    GripperCommand g;
    // 50 mm: two fingers of 25 mm travel (assets/robot/yumi.yaml); 20 N: their force limit.
    g.opening_m = NonNegative(node, "opening", 0.0, 0.05);
    g.force_n = NonNegative(node, "force", 15.0, 20.0);
    return g;
  }

  ArmAction ReadArmAction(const YamlNode& node) const {
    node.CheckKeys({"primitive", "move", "gripper"});
    ArmAction a;
    if (node.Has("primitive")) {
      const std::string p = node["primitive"].AsString();
      if (p == "none") {
        a.primitive = PrimitiveLabel::kNone;
      } else if (p == "act") {
        a.primitive = PrimitiveLabel::kAct;
      } else if (p == "stabilize") {
        a.primitive = PrimitiveLabel::kStabilize;
      } else if (p == "rearrange") {
        a.primitive = PrimitiveLabel::kRearrange;
      } else {
        node["primitive"].Fail("expected act, stabilize, rearrange or none, got '" + p + "'");
      }
    }
    if (node.Has("move")) a.move = ReadMove(node["move"]);
    if (node.Has("gripper")) a.gripper = ReadGripper(node["gripper"]);
    return a;
  }

  // `relative_to: world` (the default: the table's height, R's z) or `start` (the object's pose
  // when the trial began).
  static bool ReadRelativeTo(const YamlNode& c) {
    if (!c.Has("relative_to")) return false;
    const std::string r = c["relative_to"].AsString();
    if (r != "world" && r != "start") {
      c["relative_to"].Fail("expected world or start, got '" + r + "'");
    }
    return r == "start";
  }

  SuccessCondition ReadCondition(const YamlNode& node) const {
    const std::vector<std::string> keys = node.IsMap() ? node.Keys() : std::vector<std::string>{};
    if (keys.size() != 1) {
      node.Fail(
          "expected one of {above: ...}, {upright: ...}, {inside: ...}, {near: ...}, "
          "{apart: ...}");
    }
    const std::string kind = keys.front();
    const YamlNode c = node[kind];
    SuccessCondition s;
    if (kind == "above") {
      c.CheckKeys({"object", "point", "height", "relative_to"});
      s.kind = ConditionKind::kAbove;
      RequireObject(c["object"]);
      s.a.object = c["object"].AsString();
      if (c.Has("point")) s.a.p_OQ = c["point"].AsVector<3>();
      s.height_m = c["height"].AsDouble();
      s.from_start = ReadRelativeTo(c);
      s.label = "above(" + s.a.object + ")";
    } else if (kind == "upright") {
      c.CheckKeys({"object", "max_tilt_deg", "relative_to"});
      s.kind = ConditionKind::kUpright;
      RequireObject(c["object"]);
      s.a.object = c["object"].AsString();
      s.max_tilt_rad = Positive(c, "max_tilt_deg", 0.0, 90.0) * kDegToRad;
      s.from_start = ReadRelativeTo(c);
      s.label = "upright(" + s.a.object + ")";
    } else if (kind == "inside") {
      c.CheckKeys({"object", "point", "region"});
      s.kind = ConditionKind::kInside;
      RequireObject(c["object"]);
      s.a.object = c["object"].AsString();
      if (c.Has("point")) s.a.p_OQ = c["point"].AsVector<3>();
      const YamlNode r = c["region"];
      r.CheckKeys({"object", "min", "max"});
      RequireObject(r["object"]);
      s.region_object = r["object"].AsString();
      s.region_min = r["min"].AsVector<3>();
      s.region_max = r["max"].AsVector<3>();
      if ((s.region_min.array() >= s.region_max.array()).any()) {
        r["max"].Fail("every component of max must exceed min");
      }
      s.label = "inside(" + s.a.object + ", " + s.region_object + ")";
    } else if (kind == "near" || kind == "apart") {
      c.CheckKeys({"a", "b", "distance"});
      s.kind = kind == "near" ? ConditionKind::kNear : ConditionKind::kApart;
      s.a = ReadPoint(c["a"]);
      s.b = ReadPoint(c["b"]);
      s.distance_m = Positive(c, "distance", 0.0, 10.0);
      s.label = kind + "(" + s.a.object + ", " + s.b.object + ")";
    } else {
      node[kind].Fail("unknown condition '" + kind +
                      "' (expected above, upright, inside, near or apart)");
    }
    return s;
  }
};

// `holds:` (TaskSpec::holds): absent, every initial grasp is watched; a list names the ones to
// watch (`holds: []` watches none). Only objects in a hand from the start can be held: the
// watch starts at the trial's start.
void ReadHolds(const YamlNode& node, const Parser& parser, TaskSpec* t) {
  if (!node.IsDefined()) {
    for (const InitialGrasp& g : t->initial_grasps) t->holds.push_back({g.arm, g.object});
    return;
  }
  if (!node.IsSequence()) node.Fail("expected a list of {arm, object, max_slip}");
  for (std::size_t i = 0; i < node.size(); ++i) {
    const YamlNode h = node[i];
    h.CheckKeys({"arm", "object", "max_slip"});
    HeldObject held;
    held.arm = ReadArm(h["arm"]);
    parser.RequireObject(h["object"]);
    held.object = h["object"].AsString();
    held.max_slip_m = Positive(h, "max_slip", held.max_slip_m, 0.3);
    const bool grasped = std::any_of(
        t->initial_grasps.begin(), t->initial_grasps.end(),
        [&](const InitialGrasp& g) { return g.arm == held.arm && g.object == held.object; });
    if (!grasped) {
      h["object"].Fail("'" + held.object + "' is not in the " + robot::ToString(held.arm) +
                       " gripper at the start (initial_grasps): only objects held from the " +
                       "trial's start are watched");
    }
    for (const HeldObject& other : t->holds) {
      if (other.object == held.object) h["object"].Fail("'" + held.object + "' is held twice");
    }
    t->holds.push_back(held);
  }
}

}  // namespace

std::vector<std::string> BuiltinTaskNames() {
  std::vector<std::string> names;
  const fs::path dir = fs::path(robot::AssetDir()) / "tasks";
  if (!fs::is_directory(dir)) return names;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (entry.path().extension() == ".yaml") names.push_back(entry.path().stem().string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

TaskSpec LoadTask(const std::string& name_or_path) {
  std::string path = name_or_path;
  const bool looks_like_path =
      name_or_path.find('/') != std::string::npos || fs::path(name_or_path).extension() == ".yaml";
  if (!looks_like_path) {
    path = (fs::path(robot::AssetDir()) / "tasks" / (name_or_path + ".yaml")).string();
    if (!config::PathExists(path)) {
      std::string known;
      for (const auto& n : BuiltinTaskNames()) known += (known.empty() ? "" : ", ") + n;
      throw ConfigError("unknown task '" + config::ShownText(name_or_path) +
                        "' (built-in tasks: " + known + "; or give a path to a task .yaml file)");
    }
  }
  return LoadTaskFile(path);
}

TaskSpec LoadTaskFile(const std::string& path) {
  config::RequireRegularFile(path, "task file");
  std::ifstream in(path);
  if (!in) throw ConfigError(path + ": task file not found or unreadable");
  std::stringstream text;
  text << in.rdbuf();
  return ParseTask(text.str(), path);
}

TaskSpec ParseTask(const std::string& yaml_text, const std::string& source) {
  const YamlNode root = YamlNode::Parse(yaml_text, source);
  root.CheckKeys({"name", "description", "paradigm", "servo_arm", "tolerance", "scene",
                  "task_object", "bottleneck", "initial_grasps", "holds", "script", "randomization",
                  "success"});
  TaskSpec t;
  t.source = source;
  t.name = root["name"].AsString();
  t.description = root.StringOr("description", "");
  t.tolerance = root.StringOr("tolerance", "");
  try {
    t.paradigm = coordination::ParadigmFromString(root["paradigm"].AsString());
  } catch (const std::invalid_argument& e) {
    root["paradigm"].Fail(e.what());
  }
  t.servo_arm = root.Has("servo_arm") ? ReadArm(root["servo_arm"]) : robot::Arm::kRight;

  // Scene: table, lights and global camera from a scene file; the task's own objects.
  const YamlNode scene = root["scene"];
  scene.CheckKeys({"base", "keep_objects", "objects"});
  try {
    const std::string base = scene.StringOr("base", "default");
    const bool base_is_path =
        base.find('/') != std::string::npos || fs::path(base).extension() == ".yaml";
    t.scene = sim::LoadScene(base_is_path ? Resolve(base, source) : base);
  } catch (const ConfigError& e) {
    scene["base"].Fail(e.what());
  }
  if (!scene.BoolOr("keep_objects", false)) t.scene.objects.clear();
  t.scene.name = t.name;
  t.scene.source = source;
  Parser parser{source, {}};
  for (const auto& o : t.scene.objects) parser.object_names.insert(o.name);
  const YamlNode objects = scene["objects"];
  if (!objects.IsDefined() || objects.size() == 0) objects.Fail("a task needs objects");
  for (std::size_t i = 0; i < objects.size(); ++i) {
    const YamlNode o = objects[i];
    o.CheckKeys({"name", "file", "pose", "task_object", "texture_seed_offset", "print"});
    sim::ObjectInstance inst;
    inst.name = o["name"].AsString();
    if (inst.name.empty() || inst.name.find_first_of(" /\"<>&") != std::string::npos) {
      o["name"].Fail(
          "object names must be non-empty without spaces, '/', quotes or XML "
          "characters");
    }
    if (!parser.object_names.insert(inst.name).second) o["name"].Fail("duplicate object name");
    try {
      inst.object = sim::LoadObject(Resolve(o["file"].AsString(), source));
    } catch (const ConfigError& e) {
      o["file"].Fail(e.what());
    }
    inst.X_RO = ReadPose(o["pose"]);
    inst.task_object = o.BoolOr("task_object", false);
    const int offset = o.IntOr("texture_seed_offset", 0);
    if (offset < 0) o["texture_seed_offset"].Fail("expected a non-negative integer");
    inst.texture_seed_offset = static_cast<std::uint64_t>(offset);
    inst.plain = sim::ReadPlainPrint(o);
    t.scene.objects.push_back(std::move(inst));
  }

  parser.RequireObject(root["task_object"]);
  t.task_object = root["task_object"].AsString();
  if (!t.scene.objects[*t.scene.FindObject(t.task_object)].task_object) {
    root["task_object"].Fail("'" + t.task_object + "' must be marked task_object: true");
  }
  {
    const YamlNode b = root["bottleneck"];
    b.CheckKeys({"pose"});
    t.X_OB = ReadPose(b["pose"]);
  }

  const YamlNode grasps = root["initial_grasps"];
  for (std::size_t i = 0; grasps.IsDefined() && i < grasps.size(); ++i) {
    const YamlNode g = grasps[i];
    g.CheckKeys({"arm", "object", "pose", "opening", "force"});
    InitialGrasp grasp;
    grasp.arm = ReadArm(g["arm"]);
    parser.RequireObject(g["object"]);
    grasp.object = g["object"].AsString();
    grasp.X_EO = ReadPose(g["pose"]);
    grasp.opening_m = Positive(g, "opening", 0.0, 0.05);
    grasp.force_n = Positive(g, "force", 15.0, 20.0);
    t.initial_grasps.push_back(grasp);
  }
  ReadHolds(root["holds"], parser, &t);

  const YamlNode script = root["script"];
  if (!script.IsDefined() || !script.IsSequence() || script.size() == 0) {
    script.Fail("expected a non-empty list of phases");
  }
  std::set<std::string> phase_names;
  for (std::size_t i = 0; i < script.size(); ++i) {
    const YamlNode p = script[i];
    p.CheckKeys({"name", "left", "right", "settle_s", "min_duration_s"});
    Phase phase;
    phase.name = p.StringOr("name", "phase" + std::to_string(i));
    if (!phase_names.insert(phase.name).second) p["name"].Fail("duplicate phase name");
    phase.settle_s = NonNegative(p, "settle_s", phase.settle_s, 60.0);
    phase.min_duration_s = NonNegative(p, "min_duration_s", phase.min_duration_s, 60.0);
    for (robot::Arm arm : {robot::Arm::kLeft, robot::Arm::kRight}) {
      const std::string key = robot::ToString(arm);
      if (p.Has(key)) phase.arms[robot::Index(arm)] = parser.ReadArmAction(p[key]);
    }
    t.script.push_back(std::move(phase));
  }

  const YamlNode rnd = root["randomization"];
  rnd.CheckKeys({"objects", "yaw_deg", "offset", "max_tilt_deg", "support_keep_clear",
                 "support_top"});
  if (rnd.Has("objects")) {
    const YamlNode list = rnd["objects"];
    for (std::size_t i = 0; i < list.size(); ++i) {
      parser.RequireObject(list[i]);
      t.randomization.objects.push_back(list[i].AsString());
    }
  } else {
    t.randomization.objects.push_back(t.task_object);
  }
  if (t.randomization.objects.empty() || t.randomization.objects.front() != t.task_object) {
    rnd["objects"].Fail("the first randomized object must be the task object '" + t.task_object +
                        "'");
  }
  t.randomization.yaw_range_rad = NonNegative(rnd, "yaw_deg", 60.0, 180.0) * kDegToRad;
  t.randomization.max_tilt_rad = NonNegative(rnd, "max_tilt_deg", 30.0, 30.0) * kDegToRad;
  if (rnd.Has("offset")) {
    t.randomization.offset_range_m = rnd["offset"].AsVector<2>();
    if ((t.randomization.offset_range_m.array() < 0.0).any() ||
        (t.randomization.offset_range_m.array() > 0.5).any()) {
      rnd["offset"].Fail("offset ranges must be within [0, 0.5] m");
    }
  }
  if (rnd.Has("support_top")) {
    const YamlNode top = rnd["support_top"];
    top.CheckKeys({"center", "size"});
    if (top.Has("center")) t.randomization.support_top_center_O = top["center"].AsVector<2>();
    t.randomization.support_top_size_m = top["size"].AsVector<2>();
    if (!(t.randomization.support_top_size_m.array() > 0.0).all() ||
        (t.randomization.support_top_size_m.array() > 1.0).any()) {
      top["size"].Fail("the support top's size must be in (0, 1] m");
    }
  }
  if (rnd.Has("support_keep_clear")) {
    const YamlNode list = rnd["support_keep_clear"];
    if (!list.IsSequence()) list.Fail("must be a list of {xy: [x, y], radius: r} (m, in R)");
    for (std::size_t i = 0; i < list.size(); ++i) {
      const YamlNode k = list[i];
      k.CheckKeys({"xy", "radius"});
      RandomizationSpec::KeepClear clear;
      clear.center_R = k["xy"].AsVector<2>();
      clear.radius_m = Positive(k, "radius", 0.0, 1.0);
      t.randomization.support_keep_clear.push_back(clear);
    }
  }

  const YamlNode success = root["success"];
  success.CheckKeys({"all", "hold_s"});
  t.success.hold_s = NonNegative(success, "hold_s", 0.5, 60.0);
  const YamlNode all = success["all"];
  if (!all.IsDefined() || !all.IsSequence() || all.size() == 0) {
    all.Fail("expected a non-empty list of conditions");
  }
  for (std::size_t i = 0; i < all.size(); ++i)
    t.success.all.push_back(parser.ReadCondition(all[i]));

  // The script's primitive labels must fit the paradigm: build a skeleton plan and validate it
  // (windows are filled in by the demonstrator; here one key pose per non-act primitive).
  coordination::TaskPlan skeleton;
  skeleton.paradigm = t.paradigm;
  skeleton.servo_arm = t.servo_arm;
  for (int a = 0; a < robot::kNumArms; ++a) {
    PrimitiveLabel current = PrimitiveLabel::kNone;
    for (std::size_t i = 0; i < t.script.size(); ++i) {
      const auto& action = t.script[i].arms[a];
      if (!action || action->primitive == PrimitiveLabel::kUnchanged) continue;
      current = action->primitive;
      if (current == PrimitiveLabel::kNone) continue;
      coordination::Primitive p;
      p.t_begin_s = p.t_end_s = static_cast<double>(i);
      p.kind = current == PrimitiveLabel::kAct         ? coordination::PrimitiveKind::kAct
               : current == PrimitiveLabel::kStabilize ? coordination::PrimitiveKind::kStabilize
                                                       : coordination::PrimitiveKind::kRearrange;
      if (p.kind != coordination::PrimitiveKind::kAct) p.key_poses.emplace_back();
      if (p.kind == coordination::PrimitiveKind::kRearrange) p.object = t.task_object;
      skeleton.primitives[a].push_back(p);
    }
  }
  try {
    skeleton.Validate();
  } catch (const std::invalid_argument& e) {
    script.Fail(std::string("the primitive labels do not fit the paradigm: ") + e.what());
  }
  return t;
}

std::unique_ptr<sim::World> MakeWorld(const TaskSpec& task, const sim::WorldOptions& options) {
  auto world = std::make_unique<sim::World>(robot::DefaultRobotDescription(), task.scene, options);
  PrepareWorld(*world, task);
  return world;
}

void PrepareWorld(sim::World& world, const TaskSpec& task) {
  // Objects are written touching the table; a short run lets contacts reach equilibrium.
  constexpr double kObjectSettleS = 0.3;
  // Time for the pads to build up the grip force and the held object to stop moving.
  constexpr double kGraspSettleS = 0.5;
  world.Advance(kObjectSettleS);
  if (task.initial_grasps.empty()) return;
  // A person hands the object to the robot: it sits within the pads' play, anew in each
  // session (reality.hands, docs/reality-gap.md), drawn from the world's seed.
  const sim::HandRealism& hands = world.options().reality.hands;
  std::mt19937_64 play_rng(world.options().seed * 0x9E3779B97F4A7C15ull + 0x6A5Bull);
  std::uniform_real_distribution<double> symmetric(-1.0, 1.0);
  for (const InitialGrasp& g : task.initial_grasps) {
    world.ResetGripper(g.arm, g.opening_m);
    // The closing axis is the gripper's x (the fingers slide along it), in the TCP frame.
    const Eigen::Vector3d x_E =
        world.robot_description().arm(g.arm).gripper.X_gripper_tcp.rotation().inverse() *
        Eigen::Vector3d::UnitX();
    const Eigen::Vector3d along = x_E.unitOrthogonal(), across = x_E.cross(along);
    const double du = hands.grasp_play_m * symmetric(play_rng);
    const double dv = hands.grasp_play_m * symmetric(play_rng);
    const double turn = hands.grasp_play_rad * symmetric(play_rng);
    Pose X_E_play = Pose::Identity();
    if (hands.grasp_play) {
      X_E_play = Pose(Eigen::Quaterniond(Eigen::AngleAxisd(turn, x_E)), du * along + dv * across);
    }
    world.SetObjectPose(g.object, world.TcpPoseInRobot(g.arm) * X_E_play * g.X_EO);
    world.SetGripperTarget(g.arm, 0.0, g.force_n);
  }
  world.Advance(kGraspSettleS);
}

}  // namespace odil::tasks
