#pragma once
// Collision model of the dual-arm robot and its workcell for motion planning (FCL): capsules
// for the links, boxes for the torso, grippers, finger pads and wrist camera housings, plus the
// obstacles the controller knows of (the table; objects as estimated by perception). Built from
// the same robot::RobotDescription as the kinematics and the simulation.
//
// Self-collision pairs that touch by construction (adjacent links, and any pair already in
// contact at the home pose) are disabled once, at construction, as MoveIt's setup assistant
// does; everything else is checked, including every left-vs-right pair.

#include <memory>
#include <string>
#include <vector>

#include "odil/geometry/pose.h"
#include "odil/kinematics/arm_model.h"
#include "odil/robot/description.h"

namespace odil::planning {

struct CollisionModelOptions {
  /// Every robot shape is inflated by this much (m): a safety margin for planned motions.
  double padding_m = 0.005;
  /// Opening (m) at which finger pads are modelled (both arms); see SetGripperOpening.
  double gripper_opening_m = 0.05;
  void Validate() const;  ///< Throws std::invalid_argument naming the field.
};

/// A box obstacle in R (what perception or the workcell description provides).
struct BoxObstacle {
  std::string name;
  geometry::Pose X_RB;  ///< Box centre and orientation in R.
  Eigen::Vector3d half_size_m{0.0, 0.0, 0.0};
};

/// Which two shapes collide, for messages and tests.
struct CollisionPair {
  std::string a;
  std::string b;
};

class CollisionModel {
 public:
  CollisionModel(const robot::RobotDescription& description, CollisionModelOptions options = {});
  ~CollisionModel();
  CollisionModel(const CollisionModel&) = delete;
  CollisionModel& operator=(const CollisionModel&) = delete;

  /// Adds or replaces (by name) a static box obstacle.
  void SetBox(const BoxObstacle& box);
  void RemoveObstacle(const std::string& name);
  /// The table top (z = 0 in R) as a box obstacle.
  void AddTable(const Eigen::Vector2d& center_xy, const Eigen::Vector2d& size_xy);
  /// Finger pads are modelled at this opening (m) for `arm`.
  void SetGripperOpening(robot::Arm arm, double opening_m);
  /// Ignores contacts between `arm`'s gripper (pads and base) and obstacle `name`, e.g. the
  /// object the gripper holds or is about to grasp.
  void AllowGripperContact(robot::Arm arm, const std::string& obstacle, bool allowed = true);

  /// True if the configuration collides (self, arm-arm or with obstacles). The first pair
  /// found is written to *pair if not null.
  bool InCollision(const robot::ArmJoints& q_left, const robot::ArmJoints& q_right,
                   CollisionPair* pair = nullptr) const;
  /// As InCollision, but only pairs that involve `moving` arm's shapes count: when one arm plans
  /// while the other stands still, contacts within the standing arm (its capsules can overlap
  /// at folded elbows, where the real links do not touch) or between it and the obstacles
  /// cannot change and must not make every plan's start invalid.
  bool InCollisionFor(robot::Arm moving, const robot::ArmJoints& q_left,
                      const robot::ArmJoints& q_right, CollisionPair* pair = nullptr) const;

  /// Distance (m) between robot shapes `a` and `b` (names as in RobotShapeNames) at the
  /// configuration, between the padded shapes the checks use: the true clearance less about
  /// twice padding_m. 0 if they overlap. Throws std::invalid_argument for an unknown name.
  double Distance(const std::string& a, const std::string& b, const robot::ArmJoints& q_left,
                  const robot::ArmJoints& q_right) const;

  /// True if a shape of the left arm and one of the right arm overlap (padded shapes, the
  /// pairs InCollision checks; the torso, obstacles and each arm's own links do not count):
  /// what a coordinated motion of both arms must avoid. The pair is written to *pair.
  bool ArmsCollide(const robot::ArmJoints& q_left, const robot::ArmJoints& q_right,
                   CollisionPair* pair = nullptr) const;
  /// The smallest distance (m) between a left-arm and a right-arm shape (padded, as
  /// ArmsCollide), negative by the penetration depth where they overlap, so that it keeps a
  /// gradient through contact. The closest pair is written to *closest.
  double ArmsDistance(const robot::ArmJoints& q_left, const robot::ArmJoints& q_right,
                      CollisionPair* closest = nullptr) const;

  /// Names of the robot shapes, for tests ("left/link3", "right/finger_a", "torso", ...).
  std::vector<std::string> RobotShapeNames() const;
  /// Number of self-collision pairs disabled at construction.
  int num_disabled_pairs() const;

  const kinematics::ArmModel& arm_model(robot::Arm arm) const;
  /// How much every robot shape is inflated (CollisionModelOptions::padding_m).
  double padding_m() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace odil::planning
