#pragma once
// The evaluator: a task's success predicate (task file `success:`) measured on ground truth.
// The vocabulary (docs/tasks.md): above, upright, inside, near, apart; all must hold together,
// continuously for hold_s while the robot keeps its last targets.

#include <map>
#include <string>
#include <vector>

#include "odil/sim/world.h"
#include "odil/tasks/task_spec.h"

namespace odil::tasks {

/// One condition's measurement: `value` against `threshold` (m or rad, see `unit`).
struct Measurement {
  std::string label;
  double value = 0.0;
  double threshold = 0.0;
  std::string unit;
  bool ok = false;
  std::string detail;  ///< e.g. which axis of a region is violated.
};

struct ConditionCheck {
  bool ok = false;
  std::vector<Measurement> measurements;
  std::string reason;  ///< The first failed condition with its value; empty if ok.
};

/// Ground-truth poses of objects when a trial began, by name: what conditions with
/// `relative_to: start` are measured against.
using StartPoses = std::map<std::string, geometry::Pose>;

/// The poses `success` needs (the objects of its from_start conditions), read from the world now;
/// call it once the test scene has settled, before the robot moves.
StartPoses RecordStartPoses(const sim::World& world, const SuccessSpec& success);

/// Measures every condition once, now. Throws std::invalid_argument if a condition names an
/// object the world does not have (a task/world mismatch), or if a from_start condition's object
/// is not in `start` (or `start` is null).
ConditionCheck CheckConditions(const sim::World& world, const SuccessSpec& success,
                               const StartPoses* start = nullptr);

struct Outcome {
  bool success = false;
  std::string reason;   ///< Why not (first failed condition, and when), or "".
  double held_s = 0.0;  ///< How long the conditions held before failing (or hold_s).
  std::vector<Measurement> measurements;  ///< At the last check.
};

/// Runs the world for the predicate's hold time, checking every control period (the arms keep
/// their current targets). Success if every check passes.
/// `start`: as for CheckConditions.
Outcome Evaluate(sim::World& world, const TaskSpec& task, const StartPoses* start = nullptr);

/// Watches the task's held objects (TaskSpec::holds) on ground truth, for the evaluator: Check()
/// every control period of the servo and the replay. A hold ends for good once its arm's gripper
/// is commanded wider than at the start (the script lets go).
class HoldWatch {
 public:
  /// Records where each held object is in its TCP frame now (the trial's start).
  HoldWatch(const sim::World& world, const TaskSpec& task);
  /// "" while every hold is kept; else why the first one was lost, e.g. "pencil dropped by the
  /// right gripper during the servo (t = 12.30 s): it is 41 mm from where the gripper held it
  /// (holds max_slip 30 mm)". A loss is kept: later calls return the same text.
  const std::string& Check(const sim::World& world, const std::string& during);
  const std::string& lost() const { return lost_; }

 private:
  struct Held {
    HeldObject hold;
    geometry::Pose X_EO_start;
    double opening_start_m = 0.0;
    bool released = false;
  };
  std::vector<Held> held_;
  std::string lost_;
};

}  // namespace odil::tasks
