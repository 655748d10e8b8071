// odil task check: a fast check of a task before any trial (issue 23: a user's own task showed
// its problems only in trials). In order, each step saying what it found:
//   1. parse the task file;
//   2. compile its scene in MuJoCo, and count the resting contacts against the capacity;
//   3. run the demonstrator (on --demo-seeds world seeds: sensor noise and calibration draws)
//      and evaluate the task's success predicate on each demonstration;
//   4. for test placements of each condition: whether the servo arm reaches the test
//      bottleneck and stands there clear of everything (MuJoCo's contacts, carrying what it
//      holds), whether the demonstration adapts to the object's true motion (Eq. 1: IK,
//      joint limits and the collision model, for which arm and when), and whether the
//      demonstrator's own script performs the task there.
// Step 4 uses ground truth (the true motion, a perfect servo): it checks the task and the robot,
// not the method. Exit code 1 if steps 1-3 fail; placements that fail are reported.

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "cli_checks.h"
#include "cli_lists.h"
#include "commands.h"
#include "odil/coordination/adapt.h"
#include "odil/kinematics/ik.h"
#include "odil/tasks/checked_demonstration.h"
#include "odil/tasks/demonstrator.h"
#include "odil/tasks/evaluator.h"
#include "odil/tasks/task_spec.h"
#include "odil/tasks/test_placement.h"
#include "odil/trial/trial.h"

namespace odil::app {

namespace {

using geometry::Pose;

struct CheckArgs {
  std::string task;
  std::string task_file;
  std::string config;
  std::string conditions = "4dof,4dof+,6dof+";
  int placements = 3;
  int demo_seeds = 2;
  std::uint64_t first_seed = 1;
};

/// The demonstrator's script on `world` with the checks `odil demo` makes (the physics and the
/// arms after the script and after the predicate's hold, the predicate): "" if the task was
/// achieved, else why not.
std::string Demonstrate(sim::World& world, const tasks::TaskSpec& task, std::uint64_t seed,
                        tasks::DemonstratorResult* recorded, double* held_s) {
  tasks::DemonstratorOptions options;
  options.seed = seed;
  const tasks::CheckedDemonstration checked = tasks::DemonstrateAndCheck(world, task, options);
  *recorded = checked.recorded;
  *held_s = checked.verdict.held_s;
  return checked.Why(task.name);
}

/// The servo arm put at the test bottleneck (joints q_rad, as the robot reads them) in the
/// trial's start state at `placement`, carrying what it holds: "ok" if it touches nothing, else
/// the deepest contact. A kinematic check (no physics step): the servo must be able to stand
/// there, whatever way it took.
std::string BottleneckContacts(const tasks::TaskSpec& task, tasks::TestPlacement placement,
                               const sim::WorldOptions& world_options,
                               const robot::ArmJoints& q_rad) {
  const robot::Arm arm = task.servo_arm;
  Pose X_RO_demo_world;
  std::unique_ptr<sim::World> world =
      tasks::MakeTestWorld(task, &placement, world_options, &X_RO_demo_world);
  std::vector<std::string> carried;
  std::vector<Pose> X_EO;  // Each carried object in the TCP frame, kept as the arm moves.
  for (const tasks::HeldObject& h : task.holds) {
    if (h.arm != arm) continue;
    carried.push_back(h.object);
    X_EO.push_back(world->TcpPoseInRobot(arm).inverse() * world->ObjectPose(h.object));
  }
  world->ResetArm(arm, q_rad);
  for (std::size_t i = 0; i < carried.size(); ++i) {
    world->SetObjectPose(carried[i], world->TcpPoseInRobot(arm) * X_EO[i]);
  }
  const std::vector<sim::World::ArmContact> contacts = world->ArmContacts(arm, carried);
  if (contacts.empty()) return "ok";
  const sim::World::ArmContact& c = contacts.front();
  char text[192];
  std::snprintf(
      text, sizeof(text), "in collision: %s touches %s, %.1f mm deep%s", c.geom.c_str(),
      c.other_object.empty() ? c.other_geom.c_str() : c.other_object.c_str(), 1e3 * c.depth_m,
      contacts.size() > 1 ? (" (+" + std::to_string(contacts.size() - 1) + " more)").c_str() : "");
  return text;
}

/// The primitive of `plan` for `arm` that holds demo time t_s. One primitive ends where the next
/// begins, and a failure at a primitive's start is that primitive's: the last one that has begun.
const coordination::Primitive* PrimitiveAt(const coordination::TaskPlan& plan, robot::Arm arm,
                                           double t_s) {
  constexpr double kSameTimeS = 1e-9;
  const coordination::Primitive* found = nullptr;
  for (const coordination::Primitive& p : plan.primitives[robot::Index(arm)]) {
    if (p.t_begin_s <= t_s + kSameTimeS && t_s <= p.t_end_s + kSameTimeS) found = &p;
  }
  return found;
}

/// Which of `p`'s key poses the failed target X_RE_failed is ("key pose 2 of 6"), or which one a
/// straight line to it failed on ("on the line to key pose 4 of 6"); "" if neither.
std::string KeyPoseOf(const coordination::Primitive& p, const Pose& dX_RO,
                      const Pose& X_RE_failed) {
  const std::string of = " of " + std::to_string(p.key_poses.size());
  std::vector<Eigen::Vector3d> p_R_targets;  // Each key pose's target position in R.
  for (const coordination::KeyPose& key : p.key_poses) {
    const Pose X_RE_target = coordination::KeyPoseTarget(key, dX_RO);
    constexpr double kSamePoseM = 1e-6, kSamePoseRad = 1e-6;
    if (geometry::TranslationDistance(X_RE_target, X_RE_failed) < kSamePoseM &&
        geometry::RotationDistance(X_RE_target, X_RE_failed) < kSamePoseRad) {
      return " key pose " + std::to_string(p_R_targets.size() + 1) + of;
    }
    p_R_targets.push_back(X_RE_target.translation());
  }
  // A linear move's sample between two key poses.
  const Eigen::Vector3d p_R_failed = X_RE_failed.translation();
  for (std::size_t k = 1; k < p_R_targets.size(); ++k) {
    const Eigen::Vector3d d = p_R_targets[k] - p_R_targets[k - 1];
    if (d.squaredNorm() == 0.0) continue;
    const double u = (p_R_failed - p_R_targets[k - 1]).dot(d) / d.squaredNorm();
    constexpr double kOnTheLineM = 1e-4;
    if (u > 0.0 && u < 1.0 && (p_R_targets[k - 1] + u * d - p_R_failed).norm() < kOnTheLineM) {
      return " on the line to key pose " + std::to_string(k + 1) + of;
    }
  }
  return "";
}

/// Where the adaptation failed, for the task's author: the arm, the primitive and, for a
/// stabilize or rearrange, the key pose (KeyPoseOf), else the demo time: "(left arm, stabilize
/// key pose 2 of 3)", "(right arm, act, demo t = 4.1 s)". "" if the adaptation named no time.
std::string WhereAdaptFailed(const coordination::TaskPlan& plan,
                             const coordination::AdaptResult& adapted, const Pose& dX_RO) {
  const double t_s = adapted.failed_demo_time_s;
  if (!std::isfinite(t_s)) return "";
  std::string where = std::string(" (") + robot::ToString(adapted.failed_arm) + " arm";
  if (const coordination::Primitive* p = PrimitiveAt(plan, adapted.failed_arm, t_s)) {
    where += std::string(", ") + coordination::ToString(p->kind);
    const std::string key_pose = KeyPoseOf(*p, dX_RO, adapted.failed_X_RE);
    // The demo time of a key-pose primitive's failure is its start: it says nothing more.
    if (!key_pose.empty()) return where + key_pose + ")";
  }
  char time[48];
  std::snprintf(time, sizeof(time), ", demo t = %.1f s)", t_s);
  return where + time;
}

struct PlacementVerdict {
  std::string servo;         ///< "ok" or why the servo arm cannot be at the test bottleneck.
  std::string adapt;         ///< "ok" or the adaptation's status and where it failed.
  std::string demonstrator;  ///< "ok" or why the script fails there.
  bool ok() const { return servo == "ok" && adapt == "ok" && demonstrator == "ok"; }
};

PlacementVerdict CheckPlacement(const tasks::TaskSpec& task, const demo::Demonstration& demo,
                                const Pose& X_RO_demo, tasks::TestPlacement placement,
                                const sim::WorldOptions& world_options,
                                const trial::TrialOptions& configured) {
  PlacementVerdict v;
  const robot::RobotDescription robot = robot::DefaultRobotDescription();
  coordination::AdaptContext context(robot, trial::AdaptCollisionOptions());
  context.collision_model().AddTable(task.scene.table_center, task.scene.table_size);
  const Pose X_RO_test = placement.X_RO.at(task.task_object);
  const Pose dX_RO = X_RO_test * X_RO_demo.inverse();  // Eq. 1 with the true motion.
  const Pose X_RBt = tasks::TrueTestBottleneck(X_RO_demo, X_RO_test, demo.X_RB);
  const robot::Arm arm = task.servo_arm;
  const kinematics::IkResult ik =
      context.ik(arm).Solve(X_RBt, demo.bottleneck_state.q(arm), kinematics::IkOptions{});
  v.servo = ik.ok()
                ? BottleneckContacts(task, placement, world_options, ik.q)
                : std::string("bottleneck out of reach (") + kinematics::ToString(ik.status) + ")";
  if (ik.ok()) {
    robot::JointState current = demo.bottleneck_state;
    current.position_rad[robot::Index(arm)] = ik.q;
    const coordination::AdaptResult adapted =
        coordination::Adapt(demo.plan, demo.trajectory, dX_RO, current, context, configured.adapt);
    v.adapt = adapted.ok() ? "ok"
                           : std::string(coordination::ToString(adapted.status)) +
                                 WhereAdaptFailed(demo.plan, adapted, dX_RO);
  } else {
    v.adapt = "-";
  }
  // The demonstrator's script in the test world: can the task be done at all there?
  Pose X_RO_demo_world;
  std::unique_ptr<sim::World> world =
      tasks::MakeTestWorld(task, &placement, world_options, &X_RO_demo_world);
  tasks::DemonstratorResult recorded;
  double held_s = 0.0;
  const std::string why = Demonstrate(*world, task, 0, &recorded, &held_s);
  v.demonstrator = why.empty() ? "ok" : why;
  return v;
}

void RunTaskCheck(const CheckArgs& args) {
  if (args.task.empty() == args.task_file.empty()) {
    throw std::runtime_error("give exactly one of --task NAME or --task-file FILE");
  }
  const trial::TrialOptions configured = LoadConfigOrDefaults(args.config);
  std::vector<tasks::Condition> conditions;
  for (const std::string& c : SplitList(std::vector<std::string>{args.conditions})) {
    conditions.push_back(tasks::ConditionFromString(c));
  }
  bool failed = false;

  // 1. Parse.
  const tasks::TaskSpec task =
      args.task.empty() ? tasks::LoadTaskFile(args.task_file) : tasks::LoadTask(args.task);
  std::string holds;
  for (const tasks::HeldObject& h : task.holds) {
    holds += (holds.empty() ? "" : ", ") + h.object + " (" + robot::ToString(h.arm) + ")";
  }
  std::printf("odil task check %s (%s)\n", task.name.c_str(), task.source.c_str());
  std::printf("parse    ok: %s, servo arm %s, %zu objects, %zu phases%s\n",
              coordination::ToString(task.paradigm), robot::ToString(task.servo_arm),
              task.scene.objects.size(), task.script.size(),
              holds.empty() ? "" : (", holds " + holds).c_str());

  // 2. Compile and settle.
  sim::WorldOptions world_options = configured.world;
  world_options.seed = 0;
  std::unique_ptr<sim::World> world = tasks::MakeWorld(task, world_options);
  const int contacts = world->data()->ncon;
  const int capacity = world->model()->nconmax;
  std::printf(
      "compile  ok: %d geoms, %d bodies; resting contacts %d of the %d the model has room "
      "for (%.0f %%)%s\n",
      world->model()->ngeom, world->model()->nbody, contacts, capacity,
      100.0 * contacts / std::max(1, capacity),
      world->physics_problem().empty() ? "" : ("; PHYSICS: " + world->physics_problem()).c_str());
  if (!world->physics_problem().empty() || 2 * contacts > capacity) {
    std::printf(
        "         the resting contacts fill more than half the buffer: set "
        "world.mjcf.nconmax / njmax (docs/config.md)\n");
    failed = failed || !world->physics_problem().empty();
  }

  // 3. The demonstrator, on a few world seeds.
  std::optional<demo::Demonstration> demo;
  Pose X_RO_demo;
  for (int s = 0; s < args.demo_seeds; ++s) {
    sim::WorldOptions seeded = world_options;
    seeded.seed = static_cast<std::uint64_t>(s);
    std::unique_ptr<sim::World> w = s == 0 ? std::move(world) : tasks::MakeWorld(task, seeded);
    const Pose X_RO = w->ObjectPose(task.task_object);
    tasks::DemonstratorResult recorded;
    double held_s = 0.0;
    const std::string why =
        Demonstrate(*w, task, static_cast<std::uint64_t>(s), &recorded, &held_s);
    if (why.empty()) {
      std::printf("demo     ok (world seed %d): achieved, held %.2f s; %.1f s of motion\n", s,
                  held_s, recorded.demonstration.trajectory.duration_s());
      if (!demo) {
        demo = recorded.demonstration;
        X_RO_demo = X_RO;
      }
    } else {
      std::printf("demo     FAILED (world seed %d): %s\n", s, why.c_str());
      failed = true;
    }
  }
  if (!demo) {
    std::printf("no demonstration succeeded: the placements are not checked\n");
    throw std::runtime_error("task check of " + task.name + " failed");
  }

  // 4. Test placements.
  std::printf(
      "placements (seeds %llu-%llu of each condition; perfect servo, true object "
      "motion):\n",
      static_cast<unsigned long long>(args.first_seed),
      static_cast<unsigned long long>(args.first_seed + args.placements - 1));
  std::printf("  %-6s %4s %6s %-15s | %-28s | %-34s | %s\n", "cond", "seed", "yaw", "offset (m)",
              "servo arm at the bottleneck", "demo adapted (Eq. 1)", "demonstrator there");
  int passed = 0, total = 0;
  std::vector<std::string> failures;
  for (tasks::Condition condition : conditions) {
    for (int k = 0; k < args.placements; ++k) {
      const std::uint64_t seed = args.first_seed + static_cast<std::uint64_t>(k);
      const tasks::TestPlacement placement = tasks::SampleTestPlacement(task, condition, seed);
      const PlacementVerdict v =
          CheckPlacement(task, *demo, X_RO_demo, placement, world_options, configured);
      char offset[40];
      std::snprintf(offset, sizeof(offset), "(%+.3f, %+.3f)", placement.offset_m.x(),
                    placement.offset_m.y());
      std::printf("  %-6s %4llu %5.0f° %-15s | %-28s | %-34s | %s\n", tasks::ToString(condition),
                  static_cast<unsigned long long>(seed), placement.yaw_rad * 180.0 / M_PI, offset,
                  v.servo.c_str(), v.adapt.c_str(), v.demonstrator.c_str());
      ++total;
      if (v.ok()) {
        ++passed;
      } else {
        failures.push_back(std::string(tasks::ToString(condition)) + " seed " +
                           std::to_string(seed));
      }
    }
  }
  std::string failed_list;
  for (const std::string& f : failures) failed_list += (failed_list.empty() ? "" : ", ") + f;
  std::printf("summary: %d of %d placements pass%s\n", passed, total,
              failures.empty() ? "" : ("; not: " + failed_list).c_str());
  if (failed) throw std::runtime_error("task check of " + task.name + " failed (see above)");
}

}  // namespace

void RegisterTaskCheckCommand(CLI::App& app) {
  CLI::App* task = app.add_subcommand("task", "Work on a task file");
  task->require_subcommand(1);
  auto args = std::make_shared<CheckArgs>();
  CLI::App* cmd = task->add_subcommand(
      "check",
      "Check a task before any trial: parse, compile, the demonstrator's verdict, and "
      "test placements out of reach or in collision");
  cmd->add_option("--task", args->task, "A built-in task (odil tasks lists them)");
  cmd->add_option("--task-file", args->task_file, "A task file of your own (docs/tasks.md)");
  cmd->add_option("--conditions", args->conditions, "Conditions whose placements to check")
      ->capture_default_str();
  cmd->add_option("--placements", args->placements, "Placements (seeds) per condition")
      ->check(CLI::Range(0, 1000))
      ->capture_default_str();
  cmd->add_option("--first-seed", args->first_seed, "Seed of the first placement")
      ->check(SeedCheck())
      ->capture_default_str();
  cmd->add_option("--demo-seeds", args->demo_seeds, "World seeds the demonstrator runs on")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  AddConfigOption(*cmd, &args->config);
  cmd->callback([args] { RunTaskCheck(*args); });
}

}  // namespace odil::app
