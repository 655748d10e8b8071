#include "odil/planning/collision_model.h"

#include <fcl/fcl.h>

#include <algorithm>
#include <limits>
#include <map>
#include <set>
#include <stdexcept>

namespace odil::planning {

using geometry::Pose;
using robot::Arm;

void CollisionModelOptions::Validate() const {
  if (!(padding_m >= 0.0 && padding_m < 0.1)) {
    throw std::invalid_argument("collision padding_m must be within [0, 0.1) m");
  }
  if (!(gripper_opening_m >= 0.0 && gripper_opening_m < 0.2)) {
    throw std::invalid_argument("collision gripper_opening_m must be within [0, 0.2) m");
  }
}

namespace {

using CollisionGeometry = std::shared_ptr<fcl::CollisionGeometryd>;

fcl::Transform3d ToFcl(const Pose& X) {
  fcl::Transform3d T = fcl::Transform3d::Identity();
  T.linear() = X.rotation_matrix();
  T.translation() = X.translation();
  return T;
}

// A capsule between two points (FCL capsules are centred on their local z axis).
Pose CapsuleFrame(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const Eigen::Vector3d axis = b - a;
  const Eigen::Quaterniond q = Eigen::Quaterniond::FromTwoVectors(
      Eigen::Vector3d::UnitZ(), axis.norm() > 1e-9 ? axis : Eigen::Vector3d::UnitZ());
  return Pose(q, 0.5 * (a + b));
}

// Where a robot shape hangs: on link `link` (1..7) of `arm`, or on the gripper (link 8), or
// fixed in R (torso, arm = -1).
struct RobotShape {
  std::string name;
  int arm = -1;
  int link = 0;
  bool gripper = false;  // Part of the gripper (pads, base, housing): may touch grasp targets.
  int finger = -1;       // 0 / 1 for pads (their offset follows the opening).
  Pose X_frame_shape;    // Shape frame in its link / gripper frame (or in R for the torso).
  std::unique_ptr<fcl::CollisionObjectd> object;
};

}  // namespace

struct CollisionModel::Impl {
  CollisionModelOptions options;
  robot::RobotDescription description;
  std::vector<kinematics::ArmModel> arms;
  std::vector<RobotShape> shapes;
  std::vector<std::vector<bool>> disabled;  // Robot-robot pairs not checked.
  std::map<std::string, std::unique_ptr<fcl::CollisionObjectd>> obstacles;
  std::set<std::pair<int, std::string>> allowed_gripper_contacts;
  double opening[robot::kNumArms] = {0.05, 0.05};

  void AddShape(RobotShape shape, CollisionGeometry geometry) {
    shape.object = std::make_unique<fcl::CollisionObjectd>(geometry);
    shapes.push_back(std::move(shape));
  }

  Pose FingerOffset(int arm, int finger) const {
    const robot::GripperDescription& g = description.arms[arm].gripper;
    const double base_z = g.X_gripper_tcp.translation().z() - 0.5 * g.finger_length_m;
    const double sign = finger == 0 ? 1.0 : -1.0;
    const double x = sign * (0.5 * opening[arm] + 0.5 * g.finger_thickness_m);
    return Pose::FromTranslation(Eigen::Vector3d(x, 0.0, base_z + 0.5 * g.finger_length_m));
  }

  void Build() {
    const double pad = options.padding_m;
    {
      RobotShape torso;
      torso.name = "torso";
      torso.X_frame_shape = Pose::FromTranslation(description.torso_center);
      const Eigen::Vector3d size = 2.0 * description.torso_half_size.array() + 2.0 * pad;
      AddShape(std::move(torso), std::make_shared<fcl::Boxd>(size));
    }
    for (int a = 0; a < robot::kNumArms; ++a) {
      const robot::ArmDescription& arm = description.arms[a];
      const std::string prefix = robot::ToString(arm.arm);
      for (int i = 0; i < robot::kArmDof; ++i) {
        const robot::JointDescription& j = arm.joints[i];
        RobotShape link;
        link.name = prefix + "/link" + std::to_string(i + 1);
        link.arm = a;
        link.link = i + 1;
        link.X_frame_shape = CapsuleFrame(Eigen::Vector3d::Zero(), j.link_end);
        AddShape(std::move(link), std::make_shared<fcl::Capsuled>(
                                      j.link_radius_m + pad, std::max(j.link_end.norm(), 1e-4)));
      }
      const robot::GripperDescription& g = arm.gripper;
      const double base_z = g.X_gripper_tcp.translation().z() - 0.5 * g.finger_length_m;
      RobotShape base;
      base.name = prefix + "/gripper_base";
      base.arm = a;
      base.link = 8;
      base.gripper = true;
      base.X_frame_shape = Pose::FromTranslation(Eigen::Vector3d(0, 0, 0.5 * base_z));
      AddShape(std::move(base),
               std::make_shared<fcl::Boxd>(0.05 + 2 * pad, 0.06 + 2 * pad, base_z + 2 * pad));
      for (int f = 0; f < 2; ++f) {
        RobotShape pad_shape;
        pad_shape.name = prefix + (f == 0 ? "/finger_a" : "/finger_b");
        pad_shape.arm = a;
        pad_shape.link = 8;
        pad_shape.gripper = true;
        pad_shape.finger = f;
        AddShape(std::move(pad_shape), std::make_shared<fcl::Boxd>(g.finger_thickness_m + 2 * pad,
                                                                   g.finger_width_m + 2 * pad,
                                                                   g.finger_length_m + 2 * pad));
      }
      for (const robot::MountedCameraDescription& c : arm.cameras) {
        RobotShape housing;
        housing.name = prefix + "/" + c.name + "_housing";
        housing.arm = a;
        housing.link = 8;
        housing.gripper = true;
        // Same box the simulation draws (sim/mjcf.cc), just behind the optical centre.
        housing.X_frame_shape =
            g.X_gripper_tcp * c.X_tcp_camera * Pose::FromTranslation(Eigen::Vector3d(0, 0, -0.014));
        AddShape(std::move(housing),
                 std::make_shared<fcl::Boxd>(0.042 + 2 * pad, 0.023 + 2 * pad, 0.024 + 2 * pad));
      }
    }
  }

  // Places every robot shape for the configuration.
  void Place(const robot::ArmJoints& q_left, const robot::ArmJoints& q_right) const {
    std::array<std::array<Pose, 9>, robot::kNumArms> frames;
    for (int a = 0; a < robot::kNumArms; ++a) {
      const robot::ArmJoints& q = a == 0 ? q_left : q_right;
      for (int l = 1; l <= robot::kArmDof; ++l) frames[a][l] = arms[a].LinkPose(l, q);
      frames[a][8] = frames[a][7] * description.arms[a].gripper.X_flange_gripper;
    }
    for (const RobotShape& s : shapes) {
      Pose X_RS;
      if (s.arm < 0) {
        X_RS = s.X_frame_shape;
      } else if (s.finger >= 0) {
        X_RS = frames[s.arm][8] * FingerOffset(s.arm, s.finger);
      } else {
        X_RS = frames[s.arm][s.link] * s.X_frame_shape;
      }
      s.object->setTransform(ToFcl(X_RS));
      s.object->computeAABB();
    }
  }

  static bool Collide(const fcl::CollisionObjectd& a, const fcl::CollisionObjectd& b) {
    if (!a.getAABB().overlap(b.getAABB())) return false;
    fcl::CollisionRequestd request;
    fcl::CollisionResultd result;
    fcl::collide(&a, &b, request, result);
    return result.isCollision();
  }

  /// moving_arm < 0: every pair; otherwise only pairs with a shape of that arm.
  bool SelfCollision(CollisionPair* pair, int moving_arm = -1) const {
    for (std::size_t i = 0; i < shapes.size(); ++i) {
      for (std::size_t j = i + 1; j < shapes.size(); ++j) {
        if (disabled[i][j]) continue;
        if (moving_arm >= 0 && shapes[i].arm != moving_arm && shapes[j].arm != moving_arm) continue;
        if (Collide(*shapes[i].object, *shapes[j].object)) {
          if (pair) *pair = {shapes[i].name, shapes[j].name};
          return true;
        }
      }
    }
    return false;
  }

  bool ObstacleCollision(CollisionPair* pair, int moving_arm = -1) const {
    for (const RobotShape& s : shapes) {
      if (moving_arm >= 0 && s.arm != moving_arm) continue;
      for (const auto& [name, obstacle] : obstacles) {
        if (s.arm >= 0 && s.gripper && allowed_gripper_contacts.count({s.arm, name})) continue;
        if (Collide(*s.object, *obstacle)) {
          if (pair) *pair = {s.name, name};
          return true;
        }
      }
    }
    return false;
  }

  // Pairs of a left-arm and a right-arm shape that are checked.
  template <typename Visit>
  void ForEachArmPair(const Visit& visit) const {
    for (std::size_t i = 0; i < shapes.size(); ++i) {
      if (shapes[i].arm != 0) continue;
      for (std::size_t j = 0; j < shapes.size(); ++j) {
        if (shapes[j].arm != 1 || disabled[i][j]) continue;
        if (!visit(shapes[i], shapes[j])) return;
      }
    }
  }

  // Pairs that always touch (adjacent links, the shoulders on the torso, the gripper parts on
  // link 7) or already touch at the home pose are never checked. Links two apart on one arm are
  // not checked either: they share the short link between them (YuMi's links 3 and 5 are
  // ~10 cm), so their capsules overlap at folded elbows and wrists that the real arm reaches
  // without contact (seen: the adapted lift_rack grasp refused for left/link2 / left/link4).
  void DisableStructuralPairs() {
    const std::size_t n = shapes.size();
    disabled.assign(n, std::vector<bool>(n, false));
    Place(description.arms[0].home_rad, description.arms[1].home_rad);
    for (std::size_t i = 0; i < n; ++i) {
      for (std::size_t j = i + 1; j < n; ++j) {
        const RobotShape& a = shapes[i];
        const RobotShape& b = shapes[j];
        bool skip = false;
        if (a.arm >= 0 && a.arm == b.arm)
          skip = std::abs(a.link - b.link) <= 2 || (a.gripper && b.gripper);
        if (a.arm < 0 || b.arm < 0) skip = std::max(a.link, b.link) <= 2;
        if (!skip) skip = Collide(*a.object, *b.object);
        disabled[i][j] = disabled[j][i] = skip;
      }
    }
  }
};

CollisionModel::CollisionModel(const robot::RobotDescription& description,
                               CollisionModelOptions options)
    : impl_(std::make_unique<Impl>()) {
  options.Validate();
  impl_->options = options;
  impl_->description = description;
  impl_->opening[0] = impl_->opening[1] = options.gripper_opening_m;
  impl_->arms.push_back(kinematics::ArmModel::FromDescription(description, Arm::kLeft));
  impl_->arms.push_back(kinematics::ArmModel::FromDescription(description, Arm::kRight));
  impl_->Build();
  impl_->DisableStructuralPairs();
}

CollisionModel::~CollisionModel() = default;

void CollisionModel::SetBox(const BoxObstacle& box) {
  if (!(box.half_size_m.array() > 0.0).all() || !box.half_size_m.allFinite()) {
    throw std::invalid_argument("obstacle '" + box.name + "': half sizes must be positive");
  }
  auto object = std::make_unique<fcl::CollisionObjectd>(
      std::make_shared<fcl::Boxd>(2.0 * box.half_size_m), ToFcl(box.X_RB));
  object->computeAABB();
  impl_->obstacles[box.name] = std::move(object);
}

void CollisionModel::RemoveObstacle(const std::string& name) { impl_->obstacles.erase(name); }

void CollisionModel::AddTable(const Eigen::Vector2d& center_xy, const Eigen::Vector2d& size_xy) {
  SetBox({"table", Pose::FromTranslation(Eigen::Vector3d(center_xy.x(), center_xy.y(), -0.02)),
          Eigen::Vector3d(0.5 * size_xy.x(), 0.5 * size_xy.y(), 0.02)});
}

void CollisionModel::SetGripperOpening(Arm arm, double opening_m) {
  const double travel = impl_->description.arm(arm).gripper.finger_travel_m;
  impl_->opening[robot::Index(arm)] = std::clamp(opening_m, 0.0, 2.0 * travel);
}

void CollisionModel::AllowGripperContact(Arm arm, const std::string& obstacle, bool allowed) {
  const std::pair<int, std::string> key{robot::Index(arm), obstacle};
  if (allowed) {
    impl_->allowed_gripper_contacts.insert(key);
  } else {
    impl_->allowed_gripper_contacts.erase(key);
  }
}

bool CollisionModel::InCollision(const robot::ArmJoints& q_left, const robot::ArmJoints& q_right,
                                 CollisionPair* pair) const {
  impl_->Place(q_left, q_right);
  return impl_->SelfCollision(pair) || impl_->ObstacleCollision(pair);
}

bool CollisionModel::InCollisionFor(Arm moving, const robot::ArmJoints& q_left,
                                    const robot::ArmJoints& q_right, CollisionPair* pair) const {
  impl_->Place(q_left, q_right);
  const int arm = robot::Index(moving);
  return impl_->SelfCollision(pair, arm) || impl_->ObstacleCollision(pair, arm);
}

bool CollisionModel::ArmsCollide(const robot::ArmJoints& q_left, const robot::ArmJoints& q_right,
                                 CollisionPair* pair) const {
  impl_->Place(q_left, q_right);
  bool hit = false;
  impl_->ForEachArmPair([&](const RobotShape& a, const RobotShape& b) {
    hit = Impl::Collide(*a.object, *b.object);
    if (hit && pair) *pair = {a.name, b.name};
    return !hit;
  });
  return hit;
}

double CollisionModel::ArmsDistance(const robot::ArmJoints& q_left, const robot::ArmJoints& q_right,
                                    CollisionPair* closest) const {
  impl_->Place(q_left, q_right);
  // Apart, FCL's closed-form distances (capsules) are exact to round-off; only overlapping
  // shapes need GJK / EPA's penetration depth (signed, ~1e-6 m).
  const fcl::DistanceRequestd unsigned_request;
  fcl::DistanceRequestd signed_request;
  signed_request.enable_signed_distance = true;
  double smallest = std::numeric_limits<double>::infinity();
  impl_->ForEachArmPair([&](const RobotShape& a, const RobotShape& b) {
    fcl::DistanceResultd result;
    double d = fcl::distance(a.object.get(), b.object.get(), unsigned_request, result);
    if (d <= 0.0) {
      fcl::DistanceResultd penetration;
      d = std::min(0.0, fcl::distance(a.object.get(), b.object.get(), signed_request, penetration));
    }
    if (d < smallest) {
      smallest = d;
      if (closest) *closest = {a.name, b.name};
    }
    return true;
  });
  return smallest;
}

double CollisionModel::Distance(const std::string& a, const std::string& b,
                                const robot::ArmJoints& q_left,
                                const robot::ArmJoints& q_right) const {
  auto find = [&](const std::string& name) -> const RobotShape& {
    for (const RobotShape& s : impl_->shapes) {
      if (s.name == name) return s;
    }
    throw std::invalid_argument("CollisionModel::Distance: no robot shape '" + name + "'");
  };
  const RobotShape& shape_a = find(a);
  const RobotShape& shape_b = find(b);
  impl_->Place(q_left, q_right);
  fcl::DistanceRequestd request;
  fcl::DistanceResultd result;
  const double d = fcl::distance(shape_a.object.get(), shape_b.object.get(), request, result);
  return std::max(0.0, d);
}

std::vector<std::string> CollisionModel::RobotShapeNames() const {
  std::vector<std::string> names;
  for (const auto& s : impl_->shapes) names.push_back(s.name);
  return names;
}

int CollisionModel::num_disabled_pairs() const {
  int n = 0;
  for (std::size_t i = 0; i < impl_->shapes.size(); ++i) {
    for (std::size_t j = i + 1; j < impl_->shapes.size(); ++j) n += impl_->disabled[i][j];
  }
  return n;
}

double CollisionModel::padding_m() const { return impl_->options.padding_m; }

const kinematics::ArmModel& CollisionModel::arm_model(Arm arm) const {
  return impl_->arms[robot::Index(arm)];
}

}  // namespace odil::planning
