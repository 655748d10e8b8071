#include "odil/kinematics/ik.h"

#include <nlopt.h>

#include <Eigen/Cholesky>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "odil/geometry/so3.h"

namespace odil::kinematics {

using robot::ArmJoints;
using robot::kArmDof;
using Clock = std::chrono::steady_clock;

const char* ToString(IkStatus status) {
  switch (status) {
    case IkStatus::kSuccess:
      return "success";
    case IkStatus::kUnreachable:
      return "unreachable";
    case IkStatus::kNoSolution:
      return "no_solution";
    case IkStatus::kBudgetExhausted:
      return "budget_exhausted";
    case IkStatus::kInvalidInput:
      return "invalid_input";
  }
  return "unknown";
}

void IkOptions::Validate() const {
  auto fail = [](const std::string& what) {
    throw std::invalid_argument("kinematics::IkOptions: " + what);
  };
  if (max_iterations < 1) fail("max_iterations must be >= 1");
  if (!(position_tolerance_m > 0.0 && position_tolerance_m < 0.1)) {
    fail("position_tolerance_m must be within (0, 0.1) m");
  }
  if (!(rotation_tolerance_rad > 0.0 && rotation_tolerance_rad < 1.0)) {
    fail("rotation_tolerance_rad must be within (0, 1) rad");
  }
  if (max_restarts < 0) fail("max_restarts must be >= 0");
  if (!(rotation_weight_m > 0.0 && rotation_weight_m < 10.0)) {
    fail("rotation_weight_m must be within (0, 10) m/rad");
  }
  if (newton_max_iterations < 1) fail("newton_max_iterations must be >= 1");
  if (seed_newton_max_iterations < 1) fail("seed_newton_max_iterations must be >= 1");
  if (sqp_max_evaluations < 0) fail("sqp_max_evaluations must be >= 0 (0 disables SQP)");
  if (!(sqp_handoff_error_m >= 0.0)) fail("sqp_handoff_error_m must be >= 0 m");
  if (polish_iterations < 0) fail("polish_iterations must be >= 0");
}

namespace {

using Matrix67 = Eigen::Matrix<double, 6, kArmDof>;
using Vector6 = Eigen::Matrix<double, 6, 1>;
using Matrix7 = Eigen::Matrix<double, kArmDof, kArmDof>;

// Uniform doubles in [0, 1) from a 64-bit generator: the top 53 bits, so the sequence is the
// same with every standard library (std::uniform_real_distribution's is not specified).
double Uniform01(std::uint64_t* state) {
  // SplitMix64 (Steele, Lea & Flood 2014): tiny, fast, good enough for restart points.
  std::uint64_t z = (*state += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  z ^= z >> 31;
  return static_cast<double>(z >> 11) * 0x1.0p-53;
}

// Everything one Solve needs: the target, the tolerances, the budget and the counters.
class Problem {
 public:
  Problem(const ArmModel& model, const geometry::Pose& X_RE_target, const IkOptions& options)
      : model_(model),
        options_(options),
        R_target_(X_RE_target.rotation_matrix()),
        p_target_(X_RE_target.translation()),
        w_(options.rotation_weight_m) {}

  // Weighted residual r (6-DoF: [Δp; w Log(R R*ᵀ)]; 4-DoF: [Δp; w e_yaw; 0; 0]), its Jacobian
  // and whether q meets the tolerances.
  bool Residual(const ArmJoints& q, Vector6* r, Matrix67* Jr, TaskError* error) const {
    Eigen::Matrix3d R;
    Eigen::Vector3d p;
    ArmJacobian J;
    model_.TcpPoseAndJacobian(q, &R, &p, &J);
    r->head<3>() = p - p_target_;
    Jr->topRows<3>() = J.topRows<3>();
    double rotation_error;
    if (options_.mode == IkMode::k6Dof) {
      const Eigen::Vector3d phi = geometry::LogSO3(Eigen::Quaterniond(R * R_target_.transpose()));
      r->tail<3>() = w_ * phi;
      Jr->bottomRows<3>() = w_ * InverseLeftJacobianSO3(phi) * J.bottomRows<3>();
      rotation_error = phi.norm();
    } else {
      Eigen::Vector3d g;
      const double e = YawError(R, R_target_, &g);
      r->tail<3>() << w_ * e, 0.0, 0.0;
      Jr->row(3) = w_ * g.transpose() * J.bottomRows<3>();
      Jr->bottomRows<2>().setZero();
      rotation_error = std::abs(e);
    }
    error->position_m = r->head<3>().norm();
    error->rotation_rad = rotation_error;
    return Accept(*error);
  }

  // SQP objective f = |Δp|² + w² ρ with ρ = 3 - tr(R R*ᵀ) = 2(1 - cos θ) (6-DoF; smooth
  // everywhere, unlike θ²) or ρ = e_yaw² (4-DoF), and its gradient.
  double Objective(const ArmJoints& q, ArmJoints* gradient, TaskError* error) const {
    Eigen::Matrix3d R;
    Eigen::Vector3d p;
    ArmJacobian J;
    model_.TcpPoseAndJacobian(q, &R, &p, &J);
    const Eigen::Vector3d dp = p - p_target_;
    double f = dp.squaredNorm();
    Eigen::Vector3d d_rot;  // d(w² ρ)/dω.
    if (options_.mode == IkMode::k6Dof) {
      const Eigen::Matrix3d D = R * R_target_.transpose();
      f += w_ * w_ * (3.0 - D.trace());
      d_rot = w_ * w_ * Eigen::Vector3d(D(2, 1) - D(1, 2), D(0, 2) - D(2, 0), D(1, 0) - D(0, 1));
      error->rotation_rad = geometry::LogSO3(Eigen::Quaterniond(D)).norm();
    } else {
      Eigen::Vector3d g;
      const double e = YawError(R, R_target_, &g);
      f += w_ * w_ * e * e;
      d_rot = 2.0 * w_ * w_ * e * g;
      error->rotation_rad = std::abs(e);
    }
    error->position_m = dp.norm();
    if (gradient != nullptr) {
      *gradient = 2.0 * J.topRows<3>().transpose() * dp + J.bottomRows<3>().transpose() * d_rot;
    }
    return f;
  }

  bool Accept(const TaskError& e) const {
    return e.position_m <= options_.position_tolerance_m &&
           e.rotation_rad <= options_.rotation_tolerance_rad;
  }
  // The work budget, counted in `iterations` (never in time: see the header).
  bool BudgetSpent() const { return iterations >= options_.max_iterations; }
  // Weighted cost of an error, to rank failed attempts.
  double Cost(const TaskError& e) const {
    return e.position_m * e.position_m + w_ * w_ * e.rotation_rad * e.rotation_rad;
  }
  void Offer(const ArmJoints& q, const TaskError& e) {
    const double c = Cost(e);
    if (c < best_cost) {
      best_cost = c;
      best_q = q;
      best_error = e;
    }
  }

  const ArmModel& model() const { return model_; }
  const IkOptions& options() const { return options_; }

  int iterations = 0;
  double best_cost = std::numeric_limits<double>::infinity();
  ArmJoints best_q = ArmJoints::Zero();
  TaskError best_error;

 private:
  const ArmModel& model_;
  const IkOptions& options_;
  Eigen::Matrix3d R_target_;
  Eigen::Vector3d p_target_;
  double w_;
};

// (a) Levenberg-Marquardt on the weighted residual, clamping every step to the joint limits.
// Returns true with *q at a solution; otherwise *q is the last accepted iterate and *cost its
// weighted squared residual (m²).
bool Newton(Problem& problem, int max_iterations, ArmJoints* q, double* cost_out) {
  // Damping (m²): starts small against JᵀJ's typical eigenvalues (0.01..0.3 m² for this
  // arm) so that the first steps are nearly Gauss-Newton; the bounds stop an attempt that only
  // makes progress by shrinking its steps (stuck on a limit or in a local minimum).
  constexpr double kInitialDamping = 1e-5;
  constexpr double kMinDamping = 1e-12;
  constexpr double kMaxDamping = 1.0;
  // A step longer than this (rad, any joint) is scaled down: beyond it the linearisation is
  // meaningless and the clamped step wanders.
  constexpr double kMaxStep = 0.6;
  const ArmModel& model = problem.model();
  Vector6 r;
  Matrix67 Jr;
  TaskError error;
  *cost_out = 0.0;
  if (problem.Residual(*q, &r, &Jr, &error)) return true;
  problem.Offer(*q, error);
  double cost = r.squaredNorm();
  *cost_out = cost;
  double lambda = kInitialDamping;
  for (int it = 0; it < max_iterations; ++it) {
    ++problem.iterations;
    if (problem.BudgetSpent()) return false;
    const Matrix7 A = Jr.transpose() * Jr + lambda * Matrix7::Identity();
    ArmJoints dq = A.ldlt().solve(-Jr.transpose() * r);
    const double step = dq.cwiseAbs().maxCoeff();
    if (!(step < std::numeric_limits<double>::infinity())) return false;
    if (step > kMaxStep) dq *= kMaxStep / step;
    const ArmJoints q_new = model.ClampToLimits(*q + dq);
    Vector6 r_new;
    Matrix67 Jr_new;
    TaskError error_new;
    const bool solved = problem.Residual(q_new, &r_new, &Jr_new, &error_new);
    if (solved) {
      *q = q_new;
      return true;
    }
    const double cost_new = r_new.squaredNorm();
    if (cost_new < cost) {
      *q = q_new;
      r = r_new;
      Jr = Jr_new;
      cost = cost_new;
      *cost_out = cost;
      problem.Offer(*q, error_new);
      lambda = std::max(kMinDamping, 0.3 * lambda);
    } else {
      lambda *= 10.0;
      if (lambda > kMaxDamping) return false;
    }
  }
  return false;
}

struct SqpContext {
  Problem* problem = nullptr;
  nlopt_opt opt = nullptr;
  bool solved = false;
  ArmJoints q_solved = ArmJoints::Zero();
};

double SqpObjective(unsigned n, const double* x, double* grad, void* data) {
  auto* ctx = static_cast<SqpContext*>(data);
  Problem& problem = *ctx->problem;
  ++problem.iterations;
  // SLSQP may step a rounding error past a bound; evaluate (and accept) only in-limit points.
  const ArmJoints q = problem.model().ClampToLimits(Eigen::Map<const ArmJoints>(x, n));
  ArmJoints g;
  TaskError error;
  const double f = problem.Objective(q, grad != nullptr ? &g : nullptr, &error);
  if (grad != nullptr) Eigen::Map<ArmJoints>(grad, n) = g;
  problem.Offer(q, error);
  // Stop on the real acceptance test (stopval alone cannot express two tolerances) or when the
  // budget is spent.
  if (problem.Accept(error)) {
    ctx->solved = true;
    ctx->q_solved = q;
    nlopt_force_stop(ctx->opt);
  } else if (problem.BudgetSpent()) {
    nlopt_force_stop(ctx->opt);
  }
  return f;
}

// (b) SLSQP with the joint limits as bounds. Returns true with *q at a solution; otherwise *q
// is SLSQP's final point.
bool Sqp(Problem& problem, ArmJoints* q) {
  const IkOptions& options = problem.options();
  if (options.sqp_max_evaluations == 0) return false;
  SqpContext ctx;
  ctx.problem = &problem;
  ctx.opt = nlopt_create(NLOPT_LD_SLSQP, kArmDof);
  if (ctx.opt == nullptr) return false;
  ArmJoints lower = problem.model().lower_limits();
  ArmJoints upper = problem.model().upper_limits();
  nlopt_set_lower_bounds(ctx.opt, lower.data());
  nlopt_set_upper_bounds(ctx.opt, upper.data());
  nlopt_set_min_objective(ctx.opt, &SqpObjective, &ctx);
  nlopt_set_maxeval(ctx.opt, options.sqp_max_evaluations);
  // No nlopt_set_maxtime: the objective stops SLSQP when the work budget is spent.
  // Relative-change stops far below the tolerances (the objective is ~1e-10 m² there), so
  // that SLSQP ends on maxeval, success or a true stall.
  nlopt_set_ftol_abs(ctx.opt, 1e-16);
  nlopt_set_xtol_abs1(ctx.opt, 1e-12);
  ArmJoints x = problem.model().ClampToLimits(*q);
  double f = 0.0;
  nlopt_optimize(ctx.opt, x.data(), &f);  // Any return code: the context says what happened.
  nlopt_destroy(ctx.opt);
  if (ctx.solved) {
    *q = ctx.q_solved;
    return true;
  }
  if (x.allFinite()) *q = problem.model().ClampToLimits(x);
  return false;
}

ArmJoints RandomConfiguration(const ArmModel& model, std::uint64_t* state) {
  ArmJoints q;
  for (int i = 0; i < kArmDof; ++i) {
    const double u = Uniform01(state);
    q[i] = model.lower_limits()[i] + u * (model.upper_limits()[i] - model.lower_limits()[i]);
  }
  return q;
}

}  // namespace

IkResult IkSolver::Solve(const geometry::Pose& X_RE_target, const ArmJoints& q_seed,
                         const IkOptions& options) const {
  const Clock::time_point start = Clock::now();
  IkResult result;
  auto finish = [&](IkStatus status, std::string message) {
    result.status = status;
    result.message = std::move(message);
    result.solve_time_s = std::chrono::duration<double>(Clock::now() - start).count();
    return result;
  };
  try {
    options.Validate();
  } catch (const std::invalid_argument& e) {
    return finish(IkStatus::kInvalidInput, e.what());
  }
  if (!X_RE_target.translation().allFinite() || !X_RE_target.rotation().coeffs().allFinite()) {
    return finish(IkStatus::kInvalidInput, "the target pose X_RE is not finite");
  }
  if (!q_seed.allFinite()) return finish(IkStatus::kInvalidInput, "the seed is not finite");
  result.q = model_.ClampToLimits(q_seed);

  const double distance = (X_RE_target.translation() - model_.shoulder_R()).norm();
  if (distance > model_.reach_bound_m() + options.position_tolerance_m) {
    std::ostringstream os;
    os << "the target is " << distance << " m from the shoulder; the arm reaches at most "
       << model_.reach_bound_m() << " m";
    return finish(IkStatus::kUnreachable, os.str());
  }

  Problem problem(model_, X_RE_target, options);
  std::uint64_t rng = options.seed;
  ArmJoints q_start = result.q;
  bool exhausted = false;
  for (int attempt = 0; attempt <= options.max_restarts; ++attempt) {
    if (attempt > 0) q_start = RandomConfiguration(model_, &rng);
    result.attempts = attempt + 1;
    ArmJoints q = q_start;
    double newton_cost = 0.0;
    const int iterations =
        attempt == 0 ? options.seed_newton_max_iterations : options.newton_max_iterations;
    bool solved = Newton(problem, iterations, &q, &newton_cost);
    // Newton's clamped steps stall where a joint limit is active near the solution; SLSQP
    // treats the limits as constraints, so it takes over from there. From further away a
    // fresh start is cheaper than SQP (measured, docs/kinematics.md).
    const double handoff = options.sqp_handoff_error_m;
    if (!solved && !problem.BudgetSpent() && newton_cost < handoff * handoff) {
      solved = Sqp(problem, &q);
      if (!solved && !problem.BudgetSpent() && options.polish_iterations > 0) {
        double polish_cost = 0.0;
        solved = Newton(problem, options.polish_iterations, &q, &polish_cost);
      }
    }
    if (solved) {
      const TaskError e = ComputeTaskError(options.mode, model_.TcpPose(q), X_RE_target);
      result.q = q;
      result.position_error_m = e.position_m;
      result.rotation_error_rad = e.rotation_rad;
      result.iterations = problem.iterations;
      return finish(IkStatus::kSuccess, "");
    }
    if (problem.BudgetSpent()) {
      exhausted = true;
      break;
    }
  }
  result.iterations = problem.iterations;
  if (std::isfinite(problem.best_cost)) {
    result.q = problem.best_q;
    result.position_error_m = problem.best_error.position_m;
    result.rotation_error_rad = problem.best_error.rotation_rad;
  }
  std::ostringstream os;
  if (exhausted) {
    os << "budget exhausted (" << options.max_iterations << " iterations) after ";
  } else {
    os << "no solution after ";
  }
  os << result.attempts << " attempt(s); best error " << result.position_error_m << " m, "
     << result.rotation_error_rad << " rad";
  return finish(exhausted ? IkStatus::kBudgetExhausted : IkStatus::kNoSolution, os.str());
}

}  // namespace odil::kinematics
