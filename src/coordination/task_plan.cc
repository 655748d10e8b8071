#include "odil/coordination/task_plan.h"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace odil::coordination {
namespace {

std::string ArmName(int arm_index) { return robot::ToString(static_cast<robot::Arm>(arm_index)); }

bool AllowedFor(Paradigm paradigm, PrimitiveKind kind, bool servo_arm) {
  switch (paradigm) {
    case Paradigm::kActAct:
      return kind == PrimitiveKind::kAct;
    case Paradigm::kStabilizeAct:
      return kind != PrimitiveKind::kRearrange;
    case Paradigm::kRearrangeAct:
      // One arm rearranges, the other acts; either may also act after its rearrange.
      return true;
    case Paradigm::kRearrangeRearrange:
      return kind != PrimitiveKind::kStabilize || !servo_arm;
  }
  return false;
}

}  // namespace

const char* ToString(PrimitiveKind kind) {
  switch (kind) {
    case PrimitiveKind::kAct: return "act";
    case PrimitiveKind::kStabilize: return "stabilize";
    case PrimitiveKind::kRearrange: return "rearrange";
  }
  return "?";
}

const char* ToString(Paradigm paradigm) {
  switch (paradigm) {
    case Paradigm::kActAct: return "act-act";
    case Paradigm::kStabilizeAct: return "stabilize-act";
    case Paradigm::kRearrangeAct: return "rearrange-act";
    case Paradigm::kRearrangeRearrange: return "rearrange-rearrange";
  }
  return "?";
}

PrimitiveKind PrimitiveKindFromString(const std::string& name) {
  for (PrimitiveKind kind :
       {PrimitiveKind::kAct, PrimitiveKind::kStabilize, PrimitiveKind::kRearrange}) {
    if (name == ToString(kind)) return kind;
  }
  throw std::invalid_argument("unknown primitive '" + name +
                              "' (expected act, stabilize or rearrange)");
}

Paradigm ParadigmFromString(const std::string& name) {
  for (Paradigm paradigm : {Paradigm::kActAct, Paradigm::kStabilizeAct, Paradigm::kRearrangeAct,
                            Paradigm::kRearrangeRearrange}) {
    if (name == ToString(paradigm)) return paradigm;
  }
  throw std::invalid_argument(
      "unknown paradigm '" + name +
      "' (expected act-act, stabilize-act, rearrange-act or rearrange-rearrange)");
}

void JointTrajectory::Validate() const {
  const size_t n = t_s.size();
  if (n == 0) throw std::invalid_argument("trajectory has no samples");
  if (t_s.front() != 0.0) throw std::invalid_argument("trajectory does not start at t = 0");
  for (size_t i = 0; i < n; ++i) {
    if (!std::isfinite(t_s[i])) {
      throw std::invalid_argument("trajectory time " + std::to_string(i) + " is not finite");
    }
    if (i > 0 && !(t_s[i] > t_s[i - 1])) {
      throw std::invalid_argument("trajectory times are not strictly increasing at sample " +
                                  std::to_string(i));
    }
  }
  for (int a = 0; a < robot::kNumArms; ++a) {
    const std::string arm = ArmName(a);
    if (q_rad[a].size() != n || gripper_opening_m[a].size() != n ||
        gripper_force_n[a].size() != n) {
      std::ostringstream msg;
      msg << "trajectory of the " << arm << " arm has " << q_rad[a].size() << " joint, "
          << gripper_opening_m[a].size() << " opening and " << gripper_force_n[a].size()
          << " force samples for " << n << " times";
      throw std::invalid_argument(msg.str());
    }
    for (size_t i = 0; i < n; ++i) {
      if (!q_rad[a][i].allFinite() || !std::isfinite(gripper_opening_m[a][i]) ||
          !std::isfinite(gripper_force_n[a][i])) {
        throw std::invalid_argument("trajectory of the " + arm + " arm is not finite at sample " +
                                    std::to_string(i));
      }
      if (gripper_opening_m[a][i] < 0.0 || gripper_force_n[a][i] < 0.0) {
        throw std::invalid_argument("trajectory of the " + arm +
                                    " arm has a negative gripper command at sample " +
                                    std::to_string(i));
      }
    }
  }
}

void TaskPlan::Validate() const {
  bool any = false;
  for (int a = 0; a < robot::kNumArms; ++a) {
    const std::string arm = ArmName(a);
    const bool is_servo_arm = a == robot::Index(servo_arm);
    double previous_end_s = -1.0;
    for (size_t i = 0; i < primitives[a].size(); ++i) {
      const Primitive& p = primitives[a][i];
      const std::string what = arm + " arm primitive " + std::to_string(i) + " (" +
                               ToString(p.kind) + ")";
      any = true;
      if (!std::isfinite(p.t_begin_s) || !std::isfinite(p.t_end_s) || p.t_begin_s < 0.0 ||
          p.t_end_s < p.t_begin_s) {
        throw std::invalid_argument(what + ": window [" + std::to_string(p.t_begin_s) + ", " +
                                    std::to_string(p.t_end_s) + "] s is invalid");
      }
      if (p.t_begin_s < previous_end_s) {
        throw std::invalid_argument(what + ": overlaps the previous primitive of that arm");
      }
      previous_end_s = p.t_end_s;
      if (!AllowedFor(paradigm, p.kind, is_servo_arm)) {
        throw std::invalid_argument(what + ": not allowed in the " +
                                    std::string(ToString(paradigm)) + " paradigm");
      }
      if (p.kind == PrimitiveKind::kAct && !p.key_poses.empty()) {
        throw std::invalid_argument(what + ": an act primitive has no key poses");
      }
      if (p.kind != PrimitiveKind::kAct && p.key_poses.empty()) {
        throw std::invalid_argument(what + ": needs at least one key pose");
      }
      if (p.kind == PrimitiveKind::kRearrange && p.object.empty()) {
        throw std::invalid_argument(what + ": names no object");
      }
      for (size_t k = 0; k < p.key_poses.size(); ++k) {
        const KeyPose& key = p.key_poses[k];
        if (key.gripper_opening_m < 0.0 || key.gripper_force_n < 0.0 || key.dwell_s < 0.0 ||
            !std::isfinite(key.gripper_opening_m + key.gripper_force_n + key.dwell_s)) {
          throw std::invalid_argument(what + ": key pose " + std::to_string(k) +
                                      " has a negative or non-finite gripper command or dwell");
        }
      }
    }
  }
  if (!any) throw std::invalid_argument("task plan has no primitives");
  // Each paradigm needs its defining primitive somewhere.
  auto has = [&](PrimitiveKind kind) {
    for (const auto& arm_primitives : primitives) {
      for (const Primitive& p : arm_primitives) {
        if (p.kind == kind) return true;
      }
    }
    return false;
  };
  if (paradigm == Paradigm::kStabilizeAct && !has(PrimitiveKind::kStabilize)) {
    throw std::invalid_argument("stabilize-act plan has no stabilize primitive");
  }
  if ((paradigm == Paradigm::kRearrangeAct || paradigm == Paradigm::kRearrangeRearrange) &&
      !has(PrimitiveKind::kRearrange)) {
    throw std::invalid_argument(std::string(ToString(paradigm)) +
                                " plan has no rearrange primitive");
  }
}

}  // namespace odil::coordination
