// odil bench kinematics: IK success rate and solve times on random reachable targets (FK of
// random in-limit configurations), for random and near seeds, 6-DoF and 4-DoF, odil's
// TRAC-IK-style solver beside plain KDL ChainIkSolverPos_LMA on the same targets, seeds and
// tolerances (docs/kinematics.md quotes the table).

#include <time.h>

#include <Eigen/Core>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <kdl/chainiksolverpos_lma.hpp>
#include <kdl/jntarray.hpp>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "bench_report.h"
#include "cli_checks.h"
#include "commands.h"
#include "odil/config/output_dir.h"
#include "odil/kinematics/arm_model.h"
#include "odil/kinematics/ik.h"
#include "odil/robot/description.h"
#include "odil/trial/trial.h"

namespace odil::app {

namespace {

using kinematics::ArmModel;
using kinematics::IkMode;
using robot::ArmJoints;
using robot::kArmDof;

struct BenchKinematicsArgs {
  bool quick = false;
  int targets = 0;  // 0: 1000, or 100 with --quick.
  std::uint64_t seed = 0;
  std::string arm = "right";
  std::string out;
  bool force = false;
  std::string config;
};

// Targets with the same stream on every platform: std::mt19937_64 is fully specified, and the
// conversion to [0, 1) is done here (std::uniform_real_distribution's is not).
double Uniform01(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

ArmJoints RandomJoints(const ArmModel& model, std::mt19937_64& rng) {
  ArmJoints q;
  for (int i = 0; i < kArmDof; ++i) {
    q[i] = model.lower_limits()[i] +
           Uniform01(rng) * (model.upper_limits()[i] - model.lower_limits()[i]);
  }
  return q;
}

// Near seeds: the target configuration moved by up to this much per joint (a servo step or a
// waypoint of a Cartesian trajectory is much closer; this is a conservative "near").
constexpr double kNearSeedPerturbation = 0.1;  // rad

double ThreadCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

struct Sample {
  bool success = false;    // Within tolerance and within the limits.
  bool converged = false;  // Within tolerance, limits ignored.
  bool exhausted = false;  // Failed because the work budget ran out.
  double wall_s = 0.0;
  double cpu_s = 0.0;
  int attempts = 0;
  int iterations = 0;
};

struct Summary {
  double success_percent = 0.0;
  double converged_percent = 0.0;
  double median_ms = 0.0, p90_ms = 0.0, p99_ms = 0.0, max_ms = 0.0;
  double median_cpu_ms = 0.0, p99_cpu_ms = 0.0;
  std::int64_t exhausted = 0;
  double mean_attempts = 0.0;
  double mean_iterations = 0.0;
};

Summary Summarise(const std::vector<Sample>& samples) {
  Summary s;
  std::vector<double> wall, cpu;
  for (const Sample& x : samples) {
    s.success_percent += x.success;
    s.converged_percent += x.converged;
    s.exhausted += x.exhausted;
    s.mean_attempts += x.attempts;
    s.mean_iterations += x.iterations;
    wall.push_back(1e3 * x.wall_s);
    cpu.push_back(1e3 * x.cpu_s);
  }
  const double n = static_cast<double>(samples.size());
  s.success_percent *= 100.0 / n;
  s.converged_percent *= 100.0 / n;
  s.mean_attempts /= n;
  s.mean_iterations /= n;
  s.median_ms = Percentile(wall, 50);
  s.p90_ms = Percentile(wall, 90);
  s.p99_ms = Percentile(wall, 99);
  s.max_ms = Percentile(wall, 100);
  s.median_cpu_ms = Percentile(cpu, 50);
  s.p99_cpu_ms = Percentile(cpu, 99);
  return s;
}

// KDL's solution may leave a joint outside its limits by a multiple of 2π; wrap those back in
// where that lands within the limits (generous to the baseline; the pose is unchanged).
ArmJoints WrapIntoLimits(const ArmModel& model, ArmJoints q) {
  for (int i = 0; i < kArmDof; ++i) {
    for (double shift : {2.0 * M_PI, -2.0 * M_PI, 4.0 * M_PI, -4.0 * M_PI}) {
      if (q[i] >= model.lower_limits()[i] && q[i] <= model.upper_limits()[i]) break;
      const double wrapped = q[i] + shift;
      if (wrapped >= model.lower_limits()[i] && wrapped <= model.upper_limits()[i]) q[i] = wrapped;
    }
  }
  return q;
}

void Run(const BenchKinematicsArgs& args) {
  const int targets = args.targets > 0 ? args.targets : (args.quick ? 100 : 1000);
  const robot::Arm arm = robot::ArmFromString(args.arm);
  // Check the output folder first: never compute for minutes and then refuse to write.
  std::optional<config::OutputDir> out;
  if (!args.out.empty()) out.emplace(args.out, args.force);

  std::vector<std::string> argv = {"odil",
                                   "bench",
                                   "kinematics",
                                   "--targets",
                                   std::to_string(targets),
                                   "--seed",
                                   std::to_string(args.seed),
                                   "--arm",
                                   args.arm};
  if (!args.out.empty()) {
    argv.insert(argv.end(), {"--out", args.out});
    if (args.force) argv.push_back("--force");
  }
  if (!args.config.empty()) argv.insert(argv.end(), {"--config", args.config});
  const std::string command = ShellJoin(argv);
  const std::string load_before = LoadAverage();
  std::printf("%s\nseed %llu, %d targets, %s arm\n\n", command.c_str(),
              static_cast<unsigned long long>(args.seed), targets, args.arm.c_str());

  const ArmModel model = ArmModel::FromDescription(robot::DefaultRobotDescription(), arm);
  const kinematics::IkSolver ik(model);
  // The solver's own defaults, or with --config the replay's IK options (adapt.ik).
  const trial::TrialOptions effective = LoadConfigOrDefaults(args.config);
  kinematics::IkOptions defaults =
      args.config.empty() ? kinematics::IkOptions{} : effective.adapt.ik;

  // The same targets and seeds for every row.
  std::mt19937_64 rng(args.seed);
  std::vector<ArmJoints> q_true(targets), random_seed(targets), near_seed(targets);
  std::vector<geometry::Pose> target(targets);
  for (int i = 0; i < targets; ++i) {
    q_true[i] = RandomJoints(model, rng);
    random_seed[i] = RandomJoints(model, rng);
    ArmJoints near = q_true[i];
    for (int j = 0; j < kArmDof; ++j) {
      near[j] += kNearSeedPerturbation * (2.0 * Uniform01(rng) - 1.0);
    }
    near_seed[i] = model.ClampToLimits(near);
    target[i] = model.TcpPose(q_true[i]);
  }

  BenchTable table("IK on random reachable targets", {{"solver"},
                                                      {"mode"},
                                                      {"seed"},
                                                      {"success", "%", 1},
                                                      {"converged", "%", 1},
                                                      {"budget exhausted"},
                                                      {"median", "ms", 3},
                                                      {"p90", "ms", 3},
                                                      {"p99", "ms", 3},
                                                      {"max", "ms", 3},
                                                      {"median cpu", "ms", 3},
                                                      {"p99 cpu", "ms", 3},
                                                      {"attempts", "", 2},
                                                      {"iterations", "", 1}});
  table.SetCommand(command);
  nlohmann::json rows_meta = nlohmann::json::array();

  for (const bool near : {false, true}) {
    const std::vector<ArmJoints>& seeds = near ? near_seed : random_seed;
    for (const IkMode mode : {IkMode::k6Dof, IkMode::k4Dof}) {
      kinematics::IkOptions options = defaults;
      options.mode = mode;
      // KDL LMA stops when |L Δ| < eps, Δ = [Δp; rotation vector] (4-DoF: only its z).
      // L = (1, 1, 1, w, w, w) with eps = position tolerance and w = tolerance ratio makes that
      // imply both tolerances (before our own check, which decides).
      Eigen::Matrix<double, 6, 1> L;
      const double w = options.position_tolerance_m / options.rotation_tolerance_rad;
      if (mode == IkMode::k6Dof) {
        L << 1, 1, 1, w, w, w;
      } else {
        L << 1, 1, 1, 0, 0, w;
      }
      KDL::ChainIkSolverPos_LMA lma(model.tcp_chain(), L, options.position_tolerance_m);
      std::vector<Sample> ours, kdl;
      for (int i = 0; i < targets; ++i) {
        options.seed = args.seed * 0x9E3779B97F4A7C15ull + static_cast<std::uint64_t>(i);
        Sample s;
        const double c0 = ThreadCpuSeconds();
        const kinematics::IkResult r = ik.Solve(target[i], seeds[i], options);
        s.cpu_s = ThreadCpuSeconds() - c0;
        s.wall_s = r.solve_time_s;
        s.success = r.ok() && model.WithinLimits(r.q);
        s.converged = r.ok();
        s.exhausted = r.status == kinematics::IkStatus::kBudgetExhausted;
        s.attempts = r.attempts;
        s.iterations = r.iterations;
        ours.push_back(s);

        Sample b;
        KDL::JntArray q_init(kArmDof), q_out(kArmDof);
        q_init.data = seeds[i];
        const double b0 = ThreadCpuSeconds();
        const auto t0 = std::chrono::steady_clock::now();
        const int rc = lma.CartToJnt(
            q_init,
            KDL::Frame(
                KDL::Rotation::Quaternion(target[i].rotation().x(), target[i].rotation().y(),
                                          target[i].rotation().z(), target[i].rotation().w()),
                KDL::Vector(target[i].translation().x(), target[i].translation().y(),
                            target[i].translation().z())),
            q_out);
        b.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        b.cpu_s = ThreadCpuSeconds() - b0;
        b.attempts = 1;
        b.iterations = lma.lastNrOfIter;
        const ArmJoints q_kdl = WrapIntoLimits(model, ArmJoints(q_out.data));
        if (rc >= 0 && q_kdl.allFinite()) {
          const kinematics::TaskError e =
              kinematics::ComputeTaskError(mode, model.TcpPose(q_kdl), target[i]);
          b.converged = e.position_m <= options.position_tolerance_m &&
                        e.rotation_rad <= options.rotation_tolerance_rad;
          b.success = b.converged && model.WithinLimits(q_kdl);
        }
        kdl.push_back(b);
      }
      const char* mode_name = mode == IkMode::k6Dof ? "6-DoF" : "4-DoF";
      const char* seed_name = near ? "near" : "random";
      for (const auto& [name, samples] :
           {std::pair<const char*, const std::vector<Sample>*>{"odil", &ours},
            std::pair<const char*, const std::vector<Sample>*>{"KDL LMA", &kdl}}) {
        const Summary s = Summarise(*samples);
        const bool is_odil = samples == &ours;
        table.AddRow({std::string(name), std::string(mode_name), std::string(seed_name),
                      s.success_percent, s.converged_percent,
                      is_odil ? BenchValue(s.exhausted) : BenchValue(), s.median_ms, s.p90_ms,
                      s.p99_ms, s.max_ms, s.median_cpu_ms, s.p99_cpu_ms, s.mean_attempts,
                      s.mean_iterations});
      }
    }
  }

  char buffer[512];
  std::snprintf(buffer, sizeof(buffer),
                "%d targets X_RE = FK(q), q uniform within the %s arm's limits; seeds uniform "
                "within the limits (random) or q + U(-%.2f, %.2f) rad per joint, clamped "
                "(near).",
                targets, args.arm.c_str(), kNearSeedPerturbation, kNearSeedPerturbation);
  table.AddNote(buffer);
  std::snprintf(buffer, sizeof(buffer),
                "success: within %.0e m and %.0e rad (4-DoF: |yaw error|, roll/pitch free) and "
                "within the joint limits; converged: the tolerances, limits ignored.",
                defaults.position_tolerance_m, defaults.rotation_tolerance_rad);
  table.AddNote(buffer);
  std::snprintf(buffer, sizeof(buffer),
                "odil: IkOptions defaults (budget %d iterations). KDL LMA: one attempt "
                "from the seed, 500 iterations max, no joint limits (solutions wrapped by 2 pi "
                "into the limits where possible); 4-DoF masks its rotation error to the z "
                "component of the rotation vector, a different yaw measure than odil's.",
                defaults.max_iterations);
  table.AddNote(buffer);
  table.AddNote(
      "Times: wall clock per solve on one thread; cpu: that thread's CPU time; budget "
      "exhausted: odil failures whose work budget (max_iterations) ran out; attempts: starts "
      "tried; iterations: Newton iterations + SLSQP "
      "evaluations (KDL: LMA iterations).");
  const std::string cpu = CpuModel();
  const std::string load_after = LoadAverage();
  table.AddNote("Machine: " + (cpu.empty() ? std::string("unknown CPU") : cpu) +
                "; load average before/after: " + load_before + " / " + load_after + ".");
  table.SetMeta("seed", args.seed);
  table.SetMeta("targets", targets);
  table.SetMeta("arm", args.arm);
  table.SetMeta("near_seed_perturbation_rad", kNearSeedPerturbation);
  table.SetMeta("ik_options", {{"max_iterations", defaults.max_iterations},
                               {"position_tolerance_m", defaults.position_tolerance_m},
                               {"rotation_tolerance_rad", defaults.rotation_tolerance_rad},
                               {"max_restarts", defaults.max_restarts},
                               {"rotation_weight_m", defaults.rotation_weight_m},
                               {"newton_max_iterations", defaults.newton_max_iterations},
                               {"seed_newton_max_iterations", defaults.seed_newton_max_iterations},
                               {"sqp_max_evaluations", defaults.sqp_max_evaluations},
                               {"sqp_handoff_error_m", defaults.sqp_handoff_error_m},
                               {"polish_iterations", defaults.polish_iterations}});
  table.SetMeta("cpu", cpu);
  table.SetMeta("load_average_before", load_before);
  table.SetMeta("load_average_after", load_after);

  std::fputs(table.ToMarkdown().c_str(), stdout);
  if (out) {
    WriteBenchResults({table}, *out);
    if (!args.config.empty()) WriteConfigYaml(*out, effective);
    out->Commit();
    std::printf("\nwrote %s\n", out->target().c_str());
  }
}

}  // namespace

void RegisterBenchKinematics(CLI::App& bench) {
  auto args = std::make_shared<BenchKinematicsArgs>();
  CLI::App* cmd = bench.add_subcommand(
      "kinematics", "IK success rate and solve time: odil's solver vs KDL's LMA baseline");
  cmd->add_flag("--quick", args->quick, "100 targets instead of 1000 (a few seconds)");
  cmd->add_option("--targets", args->targets, "Number of random targets (overrides --quick)")
      ->check(CLI::Range(1, 1000000));
  cmd->add_option("--seed", args->seed, "Seed of the targets and of the IK restarts")
      ->capture_default_str()
      ->check(SeedCheck());
  cmd->add_option("--arm", args->arm, "left or right")
      ->check(CLI::IsMember({"left", "right"}))
      ->capture_default_str();
  cmd->add_option("--out", args->out, "Write results.md and results.json into this folder");
  cmd->add_flag("--force", args->force, "Replace a non-empty --out folder");
  AddConfigOption(*cmd, &args->config)
      ->description(
          "YAML configuration (docs/config.md): its adapt.ik section replaces the "
          "IK solver's defaults in the odil rows; written to OUT/config.yaml");
  cmd->callback([args] { Run(*args); });
}

}  // namespace odil::app
