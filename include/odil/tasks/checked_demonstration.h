#pragma once

// The demonstrator's script followed by the checks a demonstration must pass before anyone
// uses it: the simulation did not break, the arms did not run into each other, and the task's
// success predicate holds on the demo itself. `odil demo` and `odil task check` share it (issue
// 23: a user's own task must hear of all three from either command, in the same words).

#include <string>

#include "odil/sim/world.h"
#include "odil/tasks/demonstrator.h"
#include "odil/tasks/evaluator.h"
#include "odil/tasks/task_spec.h"

namespace odil::tasks {

struct CheckedDemonstration {
  DemonstratorResult recorded;
  /// "" or the world's physics problem (sim::World::physics_problem), first seen `broke_when`.
  std::string physics_problem;
  /// "" or the arms' collision (sim::World::arm_collision), first seen `broke_when`.
  std::string arm_collision;
  /// "during the demonstration" or "while checking the demo" (the predicate's hold steps the
  /// physics too); empty while nothing broke.
  std::string broke_when;
  /// The success predicate on the demonstration; evaluated only if the script ran to its end
  /// and nothing broke during it (else `evaluated` is false).
  Outcome verdict;
  bool evaluated = false;

  bool broken() const { return !physics_problem.empty() || !arm_collision.empty(); }
  /// The script ran, nothing broke, and the predicate holds.
  bool achieved() const { return recorded.ok() && !broken() && evaluated && verdict.success; }
  /// "" if achieved(), else the first thing that went wrong, in a sentence for the task author.
  std::string Why(const std::string& task_name) const;
};

/// Records the task's demonstration in `world` (prepared by MakeWorld, objects at their demo
/// poses; RecordDemonstration), then checks it: the physics and the arms after the script, the
/// success predicate (evaluated from the poses recorded before the script), and the physics and
/// the arms again after the predicate's hold. Stops at the first failure.
CheckedDemonstration DemonstrateAndCheck(sim::World& world, const TaskSpec& task,
                                         const DemonstratorOptions& options = {});

}  // namespace odil::tasks
