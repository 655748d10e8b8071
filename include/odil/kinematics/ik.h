#pragma once
// Position IK of one arm in the style of TRAC-IK (Beeson & Ames, Humanoids 2015; the paper's
// Cartesian controller uses TRAC-IK, Section IV "System setup"): two solvers share a work
// budget and the first solution wins —
//   (a) Newton: damped least squares (Levenberg-Marquardt) on the task error with joint-limit
//       clamping, fast near a solution;
//   (b) SQP: NLopt's SLSQP minimising the weighted squared task error with the joint limits as
//       bound constraints and the analytic gradient, robust where (a) gets stuck on a limit.
// Attempts start from the seed (so a target near FK(seed) is solved on the seed's branch:
// servoing and Cartesian trajectory adaptation rely on this), then from random configurations
// drawn uniformly within the limits. Each attempt runs Newton and hands over to SQP when Newton
// stalls close to the target (see sqp_handoff_error_m). Attempts run sequentially and are
// deterministic given IkOptions::seed: the k-th start is the same on every machine.
//
// The budget counts work, not time (TRAC-IK's budget is wall-clock time): Newton iterations
// plus SLSQP objective evaluations, over all attempts. So a solve is a pure function of its
// inputs, whatever the machine's speed or load (a trial is a function of its seed,
// docs/config.md "Reproducibility").
//
// Expected failures (unreachable target, no solution in time) are returned as an IkResult
// status; Solve never throws. It allocates only SLSQP's workspace (when SQP runs) and the
// message of a failed result.

#include <cstdint>
#include <string>

#include "odil/geometry/pose.h"
#include "odil/kinematics/arm_model.h"
#include "odil/kinematics/task_space.h"
#include "odil/robot/types.h"

namespace odil::kinematics {

struct IkOptions {
  /// Work budget of one Solve: Newton iterations + SLSQP objective evaluations, all attempts
  /// together (each costs one FK + Jacobian). The default is what TRAC-IK's default 5 ms
  /// bought on this project's development machine (~1 us per iteration, docs/kinematics.md
  /// "Budget"): a hard target then fails in a few ms instead of running through every restart.
  int max_iterations = 5000;
  /// A solution is accepted when |p_RE - p_RE*| is below this (m): 10 um, two orders below the
  /// servo's precision and well above double-precision FK noise (~1e-15 m).
  double position_tolerance_m = 1e-5;
  /// ... and the rotation error (6-DoF: angle, 4-DoF: |yaw error|) below this (rad, 0.006 deg).
  double rotation_tolerance_rad = 1e-4;
  /// Random restarts after the attempt from the seed (the budget usually ends a solve first).
  int max_restarts = 200;
  /// Seed of the restart configurations.
  std::uint64_t seed = 0;
  IkMode mode = IkMode::k6Dof;
  /// Length (m per rad) that weighs rotation against translation in both solvers' objective:
  /// the tolerances' ratio, so that both count alike near the solution.
  double rotation_weight_m = 0.1;
  /// Newton iterations per restart. A converging start needs < 10 (quadratic convergence);
  /// one that needs more is usually stuck, and a fresh start is cheaper: 12 minimised the total
  /// iterations per solve on random targets (8..20 measured, docs/kinematics.md).
  int newton_max_iterations = 12;
  /// Newton iterations of the first attempt, from the seed: more than a restart gets, because a
  /// solution found from the seed keeps the seed's branch (a restart may not).
  int seed_newton_max_iterations = 30;
  /// Objective evaluations of SLSQP per attempt (each costs one FK + Jacobian, ~0.3 us).
  int sqp_max_evaluations = 150;
  /// When Newton stops without a solution but within this weighted error (m; rotation counted
  /// through rotation_weight_m) of the target, SLSQP continues from its last iterate (a joint
  /// limit is then usually active, which SLSQP handles as a constraint); otherwise the next
  /// restart begins. 1 cm measured best on random targets (1 mm..1 cm alike; SQP after every
  /// failure doubles the median time). Infinity runs SQP after every failed Newton attempt.
  double sqp_handoff_error_m = 0.01;
  /// Newton iterations that polish an SQP result that SLSQP stopped short of the tolerances.
  int polish_iterations = 10;

  /// Throws std::invalid_argument naming the field unless every value is finite and in range.
  void Validate() const;
};

enum class IkStatus {
  kSuccess,          ///< q reaches the target within tolerance and lies within the joint limits.
  kUnreachable,      ///< The target is provably out of reach (further than the arm can extend).
  kNoSolution,       ///< Every attempt (seed + max_restarts) failed within the budget.
  kBudgetExhausted,  ///< max_iterations were spent first.
  kInvalidInput,     ///< Non-finite target or seed, or invalid options (see message).
};
const char* ToString(IkStatus status);

struct IkResult {
  IkStatus status = IkStatus::kInvalidInput;
  /// The solution; on failure the best configuration found (smallest weighted error; within
  /// the limits), or the clamped seed for kUnreachable / kInvalidInput.
  robot::ArmJoints q = robot::ArmJoints::Zero();
  double position_error_m = 0.0;    ///< Of q (see TaskError).
  double rotation_error_rad = 0.0;  ///< Of q, in the options' mode.
  int iterations = 0;               ///< Newton iterations + SLSQP evaluations, all attempts.
  int attempts = 0;                 ///< Starts tried (1 = the seed only).
  double solve_time_s = 0.0;        ///< Wall time, for reporting only: no decision reads it.
  std::string message;  ///< Empty on success; says why otherwise.
  bool ok() const { return status == IkStatus::kSuccess; }
};

class IkSolver {
 public:
  explicit IkSolver(ArmModel model) : model_(std::move(model)) {}

  const ArmModel& model() const { return model_; }

  /// Joint positions that put E at X_RE_target (in R), starting from q_seed (clamped to the
  /// limits). Thread-safe (const, no shared mutable state).
  [[nodiscard]] IkResult Solve(const geometry::Pose& X_RE_target, const robot::ArmJoints& q_seed,
                               const IkOptions& options) const;

 private:
  ArmModel model_;
};

}  // namespace odil::kinematics
