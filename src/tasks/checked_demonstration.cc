#include "odil/tasks/checked_demonstration.h"

namespace odil::tasks {

namespace {

/// Records what broke in `world`, if anything, in `out`; true if something did.
bool NoteBreakage(const sim::World& world, const char* when, CheckedDemonstration* out) {
  out->physics_problem = world.physics_problem();
  out->arm_collision = world.arm_collision();
  if (!out->broken()) return false;
  out->broke_when = when;
  return true;
}

}  // namespace

std::string CheckedDemonstration::Why(const std::string& task_name) const {
  if (!recorded.ok()) {
    if (recorded.status == DemonstratorStatus::kInterrupted) return recorded.message;
    return "the demonstrator could not perform " + task_name + ": " + recorded.message;
  }
  // The task author must hear of a broken simulation (issue 23: 92 resting contacts filled
  // MuJoCo's buffer and the grippers closed through the bar, with one line on stderr) and of
  // arms that ran into each other (the script's paths cross).
  if (!physics_problem.empty()) {
    return "the simulation of " + task_name + " broke " + broke_when + " (" + physics_problem + ")";
  }
  if (!arm_collision.empty()) {
    return "in the demonstration of " + task_name + " " + arm_collision + " (" + broke_when +
           "): the script's paths cross";
  }
  if (evaluated && !verdict.success) {
    return "the demonstration of " + task_name + " did not achieve the task: " + verdict.reason;
  }
  return "";
}

CheckedDemonstration DemonstrateAndCheck(sim::World& world, const TaskSpec& task,
                                         const DemonstratorOptions& options) {
  CheckedDemonstration out;
  // Poses before the script: the predicate's "moved by" and "lifted by" terms start here.
  const StartPoses start = RecordStartPoses(world, task.success);
  out.recorded = RecordDemonstration(world, task, options);
  if (!out.recorded.ok()) return out;
  if (NoteBreakage(world, "during the demonstration", &out)) return out;
  out.verdict = Evaluate(world, task, &start);
  out.evaluated = true;
  NoteBreakage(world, "while checking the demo", &out);
  return out;
}

}  // namespace odil::tasks
