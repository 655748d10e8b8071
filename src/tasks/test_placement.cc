#include "odil/tasks/test_placement.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iomanip>
#include <iterator>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "odil/robot/description.h"
#include "odil/sim/scene.h"

#include "odil/geometry/so3.h"

namespace odil::tasks {

using geometry::Pose;

const char* ToString(Condition condition) {
  switch (condition) {
    case Condition::k4Dof:
      return "4dof";
    case Condition::k4DofPlus:
      return "4dof+";
    case Condition::k6DofPlus:
      return "6dof+";
  }
  return "?";
}

Condition ConditionFromString(const std::string& name) {
  for (Condition c : {Condition::k4Dof, Condition::k4DofPlus, Condition::k6DofPlus}) {
    if (name == ToString(c)) return c;
  }
  throw std::invalid_argument("unknown test condition '" + name +
                              "' (expected 4dof, 4dof+ or 6dof+)");
}

namespace {

// SplitMix64 (Steele, Lea & Flood 2014): the same stream on every machine and standard library
// (std::uniform_real_distribution is not specified bit-exactly), so trial k is reproducible.
struct SplitMix64 {
  std::uint64_t state;
  std::uint64_t Next() {
    std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  /// Uniform in [-range, range].
  double Symmetric(double range) {
    const double u = static_cast<double>(Next() >> 11) * 0x1.0p-53;  // [0, 1)
    return range * (2.0 * u - 1.0);
  }
  /// Uniform in [lo, hi).
  double Uniform(double lo, double hi) {
    const double u = static_cast<double>(Next() >> 11) * 0x1.0p-53;
    return lo + (hi - lo) * u;
  }
  /// Uniform in {0, ..., n - 1} (n > 0); the modulo bias is below 1e-17 for the n used here.
  std::size_t Index(std::size_t n) { return static_cast<std::size_t>(Next() % n); }
};

// --- Object extents from their MJCF fragments -------------------------------------------------

/// An axis-aligned box in the object's frame bounding one geom.
struct GeomBox {
  Eigen::Vector3d center_O = Eigen::Vector3d::Zero();
  Eigen::Vector3d half = Eigen::Vector3d::Zero();
};

std::string Attribute(const std::string& tag, const std::string& name) {
  const std::string key = " " + name + "=\"";
  const std::size_t at = tag.find(key);
  if (at == std::string::npos) return "";
  const std::size_t begin = at + key.size();
  const std::size_t end = tag.find('"', begin);
  return end == std::string::npos ? "" : tag.substr(begin, end - begin);
}

std::vector<double> Numbers(const std::string& text) {
  std::vector<double> v;
  std::stringstream ss(text);
  for (double x; ss >> x;) v.push_back(x);
  return v;
}

/// Bounding boxes of the fragment's geoms (box, sphere, cylinder, capsule, ellipsoid; `pos` +
/// `size` or `fromto`). A rotated geom (euler / quat / axisangle / xyaxes / zaxis) gets a cube
/// of its largest extent, so the boxes stay conservative. Geoms inside nested bodies are taken
/// in the object's frame as if their body had no offset (the built-in objects have none).
std::vector<GeomBox> ObjectBoxes(const sim::ObjectDescription& object) {
  std::vector<GeomBox> boxes;
  const std::string& xml = object.mjcf_fragment;
  for (std::size_t at = xml.find("<geom"); at != std::string::npos; at = xml.find("<geom", at + 1)) {
    const std::size_t end = xml.find('>', at);
    if (end == std::string::npos) break;
    const std::string tag = " " + xml.substr(at + 5, end - at - 5);
    const std::string type = Attribute(tag, "type").empty() ? "sphere" : Attribute(tag, "type");
    if (type == "plane" || type == "hfield" || type == "mesh") continue;
    std::vector<double> size = Numbers(Attribute(tag, "size"));
    size.resize(3, size.empty() ? 0.0 : size.back());
    GeomBox b;
    const std::vector<double> fromto = Numbers(Attribute(tag, "fromto"));
    if (fromto.size() == 6) {
      const Eigen::Vector3d a(fromto[0], fromto[1], fromto[2]), c(fromto[3], fromto[4], fromto[5]);
      b.center_O = 0.5 * (a + c);
      b.half = 0.5 * (a - c).cwiseAbs() + Eigen::Vector3d::Constant(size[0]);
    } else {
      const std::vector<double> pos = Numbers(Attribute(tag, "pos"));
      if (pos.size() == 3) b.center_O = Eigen::Vector3d(pos[0], pos[1], pos[2]);
      if (type == "box" || type == "ellipsoid") {
        b.half = Eigen::Vector3d(size[0], size[1], size[2]);
      } else if (type == "cylinder") {
        b.half = Eigen::Vector3d(size[0], size[0], size[1]);
      } else if (type == "capsule") {
        b.half = Eigen::Vector3d(size[0], size[0], size[1] + size[0]);
      } else {  // sphere
        b.half = Eigen::Vector3d::Constant(size[0]);
      }
      for (const char* rotation : {"euler", "quat", "axisangle", "xyaxes", "zaxis"}) {
        if (!Attribute(tag, rotation).empty()) b.half = Eigen::Vector3d::Constant(b.half.norm());
      }
    }
    boxes.push_back(b);
  }
  return boxes;
}

/// The object's footprint: a circle in its frame's xy plane containing every geom.
struct Footprint {
  Eigen::Vector2d center_O = Eigen::Vector2d::Zero();
  double radius_m = 0.05;  // Objects without geoms we can read: a nominal 5 cm.
};

Footprint ObjectFootprint(const sim::ObjectDescription& object) {
  const std::vector<GeomBox> boxes = ObjectBoxes(object);
  if (boxes.empty()) return {};
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(1e9), hi = -lo;
  for (const GeomBox& b : boxes) {
    lo = lo.cwiseMin((b.center_O - b.half).head<2>());
    hi = hi.cwiseMax((b.center_O + b.half).head<2>());
  }
  Footprint f;
  f.center_O = 0.5 * (lo + hi);
  f.radius_m = 0.5 * (hi - lo).norm();
  return f;
}

/// The 6dof+ support's top in the object's frame: its centre and size.
struct SupportTop {
  Eigen::Vector2d center_O = Eigen::Vector2d::Zero();
  Eigen::Vector2d size_m = Eigen::Vector2d::Zero();
};

// Distance from a point to a convex polygon (corners in order), 0 inside it.
double DistanceToConvexPolygon(const Eigen::Vector2d& q, const std::vector<Eigen::Vector2d>& poly) {
  const std::size_t n = poly.size();
  bool inside = true;
  double sign = 0.0;
  double d = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d& a = poly[i];
    const Eigen::Vector2d& b = poly[(i + 1) % n];
    const Eigen::Vector2d ab = b - a;
    const double cross = ab.x() * (q - a).y() - ab.y() * (q - a).x();
    if (sign == 0.0) sign = cross;
    if (cross * sign < 0.0) inside = false;
    const double t = std::clamp((q - a).dot(ab) / std::max(ab.squaredNorm(), 1e-18), 0.0, 1.0);
    d = std::min(d, (a + t * ab - q).norm());
  }
  return inside ? 0.0 : d;
}

SupportTop SupportTopFor(const sim::ObjectDescription& object, const ClutterOptions& clutter) {
  // The top must carry the object at any yaw it has relative to it; it turns with the object,
  // so the object's own bounding box plus a 2 cm rim, centred on the box (a pan's handle
  // reaches 17 cm from its origin on one side and 6 cm on the other: a top centred on the
  // origin reached 19 cm towards where the rearranging arm sets the pan down), and at least
  // the configured size.
  constexpr double kRimM = 0.02;
  SupportTop top;
  top.size_m = clutter.support_size_m;
  const std::vector<GeomBox> boxes = ObjectBoxes(object);
  if (boxes.empty()) return top;
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(1e9), hi = -lo;
  for (const GeomBox& b : boxes) {
    lo = lo.cwiseMin((b.center_O - b.half).head<2>());
    hi = hi.cwiseMax((b.center_O + b.half).head<2>());
  }
  top.center_O = 0.5 * (lo + hi);
  top.size_m = (hi - lo + Eigen::Vector2d::Constant(2.0 * kRimM)).cwiseMax(top.size_m);
  return top;
}

// --- The + conditions' changes --------------------------------------------------------------

/// Another table top and backdrop, and other lighting (paper Section IV-B: background changes;
/// it found illumination matters for stage 3).
void ChangeLooks(const ClutterOptions& clutter, SplitMix64& rng, SplitMix64& colour_rng,
                 sim::SceneDescription* scene) {
  const sim::TexturePattern patterns[] = {sim::TexturePattern::kWood, sim::TexturePattern::kSpeckle,
                                          sim::TexturePattern::kChecker, sim::TexturePattern::kUniform};
  sim::MaterialSpec& table = scene->table_material;
  table.texture.pattern = patterns[rng.Index(4)];
  table.texture.seed = rng.Next() % 100000;
  for (double& c : table.texture.base_rgb) c = rng.Uniform(0.25, 0.85);
  sim::MaterialSpec& backdrop = scene->background_material;
  backdrop.texture.pattern = sim::TexturePattern::kUniform;
  for (double& c : backdrop.texture.base_rgb) c = rng.Uniform(0.3, 0.9);
  for (sim::LightSpec& light : scene->lights) {
    const double scale = rng.Uniform(clutter.light_scale_min, clutter.light_scale_max);
    light.diffuse *= scale;
    light.ambient *= rng.Uniform(0.7, 1.3);
    light.pos_R += Eigen::Vector3d(rng.Symmetric(0.3), rng.Symmetric(0.3), 0.0);
  }
  // Each light's colour temperature (world.reality.lighting maps the draw to kelvin). From a
  // stream of its own, so that the distractors and the occluder drawn after this are where
  // they were before lights had colours.
  for (sim::LightSpec& light : scene->lights) light.colour_draw = colour_rng.Uniform(0.0, 1.0);
}

sim::MaterialSpec PlainMaterial(const std::string& name, sim::TexturePattern pattern,
                                std::uint64_t seed) {
  sim::MaterialSpec m;
  m.name = name;
  m.cube = true;
  m.texture.pattern = pattern;
  m.texture.seed = seed;
  return m;
}

sim::ObjectInstance SupportInstance(const std::string& name, const Pose& X_R_top,
                                    const Eigen::Vector2d& size_m, std::uint64_t seed) {
  constexpr double kHalfThickness = 0.1;  // Deep enough that no tilt shows its underside.
  sim::ObjectInstance inst;
  inst.name = name;
  inst.object.type_name = "tilt_support";
  inst.object.source = "6dof+ condition (src/tasks/test_placement.cc)";
  inst.object.free = false;  // Static: it neither slides nor collides with the table plane.
  inst.object.materials = {PlainMaterial("wood", sim::TexturePattern::kWood, seed % 100000)};
  std::ostringstream xml;
  xml << "<geom name=\"${name}/top\" type=\"box\" size=\"" << 0.5 * size_m.x() << " "
      << 0.5 * size_m.y() << " " << kHalfThickness << "\" pos=\"0 0 " << -kHalfThickness
      << "\" material=\"${name}/wood\" friction=\"1.2 0.01 0.001\" contype=\"2\" conaffinity=\"3\"/>";
  inst.object.mjcf_fragment = xml.str();
  inst.X_RO = X_R_top;
  return inst;
}

/// A keep-out circle on the table.
struct Circle {
  Eigen::Vector2d center;
  double radius;
};

std::vector<Circle> OccupiedCircles(const TaskSpec& task, const TestPlacement& p) {
  std::vector<Circle> circles;
  for (const sim::ObjectInstance& o : p.scene.objects) {
    bool held = false;  // Objects in a gripper from the start are not on the table.
    for (const InitialGrasp& g : task.initial_grasps) held = held || g.object == o.name;
    if (held) continue;
    const Footprint f = ObjectFootprint(o.object);
    if (o.name == p.support) {
      const std::vector<GeomBox> boxes = ObjectBoxes(o.object);
      const double r = boxes.empty() ? 0.2 : boxes[0].half.head<2>().norm();
      circles.push_back({o.X_RO.translation().head<2>(), r});
      continue;
    }
    const Eigen::Vector3d c = o.X_RO * Eigen::Vector3d(f.center_O.x(), f.center_O.y(), 0.0);
    circles.push_back({c.head<2>(), f.radius_m});
  }
  return circles;
}

bool Fits(const Circle& c, const std::vector<Circle>& occupied, const sim::SceneDescription& scene,
          double gap_m) {
  const Eigen::Vector2d lo = scene.table_center - 0.5 * scene.table_size;
  const Eigen::Vector2d hi = scene.table_center + 0.5 * scene.table_size;
  if ((c.center.array() - c.radius < lo.array() + 0.02).any() ||
      (c.center.array() + c.radius > hi.array() - 0.02).any()) {
    return false;
  }
  for (const Circle& o : occupied) {
    if ((c.center - o.center).norm() < c.radius + o.radius + gap_m) return false;
  }
  return true;
}

/// Distractors on free spots of the table: the task object's own shape with another print
/// ("similar-looking", the paper's hardest distractor), then objects of the benchmark set.
void AddDistractors(const TaskSpec& task, const ClutterOptions& clutter, SplitMix64& rng,
                    TestPlacement* p) {
  static const char* kObjects[] = {"bench_book", "bench_bottle", "bench_can", "bench_checker_block",
                                   "bench_jar", "bench_l_block", "bench_speckle_box", "bench_stack",
                                   "bench_tea_box", "bench_wood_crate", "mug", "textured_box"};
  const sim::ObjectInstance& target = *std::find_if(
      p->scene.objects.begin(), p->scene.objects.end(),
      [&](const sim::ObjectInstance& o) { return o.name == task.task_object; });
  std::vector<Circle> occupied = OccupiedCircles(task, *p);
  std::vector<std::string> missing;
  for (int k = 0; k < clutter.num_distractors; ++k) {
    sim::ObjectInstance inst;
    inst.name = "distractor_" + std::to_string(k);
    inst.task_object = false;
    if (k == 0) {
      inst.object = target.object;
      inst.texture_seed_offset = target.texture_seed_offset + 1000 + rng.Next() % 1000;
      inst.plain = target.plain;  // A plain object's look-alike is plain, in another colour.
      // Another seed would draw an object of given uniform colours the same: an identical twin
      // that no camera can tell from the task object (a user's plain jar, docs/examples/jar_lid,
      // converged on its twin 24 cm away). Its colours are changed instead; no draw is taken
      // from `rng`, so every other placement is as before.
      inst.recoloured = sim::LooksTheSameWhateverTheSeed(inst);
    } else {
      const std::string file = std::string("objects/") + kObjects[rng.Index(std::size(kObjects))] + ".yaml";
      inst.object = sim::LoadObject((std::filesystem::path(robot::AssetDir()) / file).string());
      inst.texture_seed_offset = rng.Next() % 1000;
    }
    const Footprint f = ObjectFootprint(inst.object);
    bool placed = false;
    for (int attempt = 0; attempt < 200 && !placed; ++attempt) {
      const double yaw = rng.Symmetric(M_PI);
      const Eigen::Vector2d lo = p->scene.table_center - 0.5 * p->scene.table_size;
      const Eigen::Vector2d hi = p->scene.table_center + 0.5 * p->scene.table_size;
      const Eigen::Vector2d xy(rng.Uniform(lo.x(), hi.x()), rng.Uniform(lo.y(), hi.y()));
      const Eigen::Matrix2d R = Eigen::Rotation2Dd(yaw).toRotationMatrix();
      const Circle c{xy + R * f.center_O, f.radius_m};
      if (!Fits(c, occupied, p->scene, clutter.min_gap_m)) continue;
      inst.X_RO = Pose(Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ())),
                       Eigen::Vector3d(xy.x(), xy.y(), 0.0));
      occupied.push_back(c);
      placed = true;
    }
    if (!placed) {
      missing.push_back(inst.name + " (" + inst.object.type_name + ")");
      continue;
    }
    p->distractors.push_back(inst.name);
    p->scene.objects.push_back(inst);
  }
  if (!missing.empty()) {
    std::string list;
    for (const std::string& m : missing) list += (list.empty() ? "" : ", ") + m;
    p->note += "no free spot on the table for " + list + "; ";
  }
}

/// Points on the camera-facing sides of the object's geom boxes, in R.
std::vector<Eigen::Vector3d> FacingPoints(const sim::ObjectDescription& object, const Pose& X_RO,
                                          const Eigen::Vector3d& p_R_camera) {
  std::vector<Eigen::Vector3d> points;
  constexpr int kGrid = 4;
  for (const GeomBox& b : ObjectBoxes(object)) {
    for (int axis = 0; axis < 3; ++axis) {
      for (double side : {-1.0, 1.0}) {
        Eigen::Vector3d n_O = Eigen::Vector3d::Zero();
        n_O[axis] = side;
        const Eigen::Vector3d face_O = b.center_O + side * b.half[axis] * Eigen::Vector3d::Unit(axis);
        if ((X_RO.rotation() * n_O).dot(p_R_camera - X_RO * face_O) <= 0.0) continue;
        const int u = (axis + 1) % 3, v = (axis + 2) % 3;
        for (int i = 0; i < kGrid; ++i) {
          for (int j = 0; j < kGrid; ++j) {
            Eigen::Vector3d q_O = face_O;
            q_O[u] += b.half[u] * (2.0 * (i + 0.5) / kGrid - 1.0);
            q_O[v] += b.half[v] * (2.0 * (j + 0.5) / kGrid - 1.0);
            points.push_back(X_RO * q_O);
          }
        }
      }
    }
  }
  return points;
}

/// True if the segment a -> b passes through the box (slab test in the box frame).
bool SegmentHitsBox(const Eigen::Vector3d& a_R, const Eigen::Vector3d& b_R, const Pose& X_RBox,
                    const Eigen::Vector3d& half) {
  const Eigen::Vector3d a = X_RBox.inverse() * a_R, d = X_RBox.inverse() * b_R - a;
  double t0 = 0.0, t1 = 1.0;
  for (int i = 0; i < 3; ++i) {
    if (std::abs(d[i]) < 1e-12) {
      if (std::abs(a[i]) > half[i]) return false;
      continue;
    }
    double ta = (-half[i] - a[i]) / d[i], tb = (half[i] - a[i]) / d[i];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
    if (t0 > t1) return false;
  }
  return true;
}

/// A board standing on the table between the global camera and the task object, hiding
/// occluded_min..max of the object's camera-facing surface (estimated on the geom boxes; the
/// tests measure the rendered share).
void AddOccluder(const TaskSpec& task, const ClutterOptions& clutter, SplitMix64& rng,
                 TestPlacement* p) {
  const sim::ObjectInstance& target = *std::find_if(
      p->scene.objects.begin(), p->scene.objects.end(),
      [&](const sim::ObjectInstance& o) { return o.name == task.task_object; });
  const Eigen::Vector3d p_R_camera = p->scene.global_camera.X_RC.translation();
  const std::vector<Eigen::Vector3d> points = FacingPoints(target.object, target.X_RO, p_R_camera);
  if (points.empty()) {
    p->note += "no occluder (the task object has no readable geoms); ";
    return;
  }
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& q : points) centroid += q;
  centroid /= static_cast<double>(points.size());
  const Eigen::Vector2d u = (p_R_camera - centroid).head<2>().normalized();
  const Eigen::Vector2d v(-u.y(), u.x());
  const double yaw = std::atan2(u.y(), u.x());
  const std::vector<Circle> occupied = OccupiedCircles(task, *p);
  const Footprint f = ObjectFootprint(target.object);
  struct Candidate {
    Pose X_R_box;
    Eigen::Vector3d half;
    double fraction;
  };
  std::vector<Candidate> valid;
  constexpr double kHalfThickness = 0.01;
  int fitting = 0;  // Candidates clear of everything (for the note).
  double best_fraction = 0.0;
  // The share hidden grows with the board's height, so for each spot the height that hides
  // a drawn target share is found by bisection (a fixed list of heights skips over small or
  // raised objects' whole range).
  const double share = rng.Uniform(clutter.occluded_min, clutter.occluded_max);
  // Past the object's footprint by d; the far ones clear a 6dof+ support.
  for (double d : {0.04, 0.07, 0.10, 0.14, 0.20, 0.27, 0.35}) {
    for (double s : {-0.5, -0.25, 0.0, 0.25, 0.5}) {
      for (double width : {0.06, 0.10}) {
        const Eigen::Vector2d xy = centroid.head<2>() + u * (f.radius_m + d) + v * (s * f.radius_m);
        const Circle c{xy, Eigen::Vector2d(kHalfThickness, 0.5 * width).norm()};
        if (!Fits(c, occupied, p->scene, clutter.min_gap_m)) continue;
        ++fitting;
        auto board = [&](double height) {
          const Eigen::Vector3d half(kHalfThickness, 0.5 * width, 0.5 * height);
          const Pose X_R_box(Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ())),
                             Eigen::Vector3d(xy.x(), xy.y(), half.z()));
          int hidden = 0;
          for (const Eigen::Vector3d& q : points) {
            hidden += SegmentHitsBox(p_R_camera, q, X_R_box, half) ? 1 : 0;
          }
          return Candidate{X_R_box, half, static_cast<double>(hidden) / points.size()};
        };
        double lo = 0.02, hi = 0.40;
        if (board(hi).fraction < clutter.occluded_min) {
          best_fraction = std::max(best_fraction, board(hi).fraction);
          continue;
        }
        for (int i = 0; i < 14; ++i) {
          const double mid = 0.5 * (lo + hi);
          (board(mid).fraction < share ? lo : hi) = mid;
        }
        const Candidate candidate = board(hi);
        best_fraction = std::max(best_fraction, candidate.fraction);
        if (candidate.fraction >= clutter.occluded_min && candidate.fraction <= clutter.occluded_max) {
          valid.push_back(candidate);
        }
      }
    }
  }
  if (valid.empty()) {
    char why[200];
    std::snprintf(why, sizeof(why),
                  "no occluder: none of %d free positions hides %.0f-%.0f%% of the object "
                  "(at most %.0f%% below the tallest board); ", fitting, 100 * clutter.occluded_min,
                  100 * clutter.occluded_max, 100 * best_fraction);
    p->note += why;
    return;
  }
  const Candidate& chosen = valid[rng.Index(valid.size())];
  p->occluded_fraction = chosen.fraction;
  sim::ObjectInstance inst;
  inst.name = "occluder";
  inst.object.type_name = "occluder_board";
  inst.object.source = "4dof+ condition (src/tasks/test_placement.cc)";
  inst.object.free = true;  // Heavy enough to stay put, but an arm that hits it pushes it.
  inst.object.materials = {PlainMaterial("paint", sim::TexturePattern::kSpeckle, rng.Next() % 100000)};
  std::ostringstream xml;
  xml << "<geom name=\"${name}/board\" type=\"box\" size=\"" << chosen.half.x() << " "
      << chosen.half.y() << " " << chosen.half.z() << "\" pos=\"0 0 " << chosen.half.z()
      << "\" material=\"${name}/paint\" mass=\"1.5\" friction=\"1.0 0.01 0.001\" contype=\"2\" "
         "conaffinity=\"3\"/>";
  inst.object.mjcf_fragment = xml.str();
  inst.X_RO = chosen.X_R_box * Pose::FromTranslation(Eigen::Vector3d(0.0, 0.0, -chosen.half.z()));
  p->occluder = inst.name;
  p->scene.objects.push_back(inst);
}

}  // namespace

TestPlacement SampleTestPlacement(const TaskSpec& task, Condition condition, std::uint64_t seed,
                                  const ClutterOptions& clutter) {
  TestPlacement p;
  p.condition = condition;
  p.seed = seed;
  p.scene = task.scene;
  SplitMix64 rng{seed};
  // The 4dof draws come first and from the trial's own stream, so a seed gives the same yaw and
  // offset under every condition: 4dof, 4dof+ and 6dof+ differ only by what they add.
  p.yaw_rad = rng.Symmetric(task.randomization.yaw_range_rad);
  p.offset_m.x() = rng.Symmetric(task.randomization.offset_range_m.x());
  p.offset_m.y() = rng.Symmetric(task.randomization.offset_range_m.y());
  SplitMix64 extra{seed ^ 0x6A09E667F3BCC909ull};  // The + conditions' own stream.
  if (condition == Condition::k6DofPlus) {
    // Uniform in the square of tilts about x and y, rejected outside the 30° disc, so that "up
    // to 30°" bounds the tilt itself (the angle between the object's z and the vertical). A
    // task may allow less (RandomizationSpec::max_tilt_rad).
    const double max_tilt_rad = std::min(clutter.max_tilt_rad, task.randomization.max_tilt_rad);
    do {
      p.tilt_rad = {extra.Symmetric(max_tilt_rad), extra.Symmetric(max_tilt_rad)};
    } while (p.tilt_rad.norm() > max_tilt_rad);
  }
  const auto pivot_index = task.scene.FindObject(task.task_object);
  if (!pivot_index) throw std::invalid_argument("task object not in the task's scene");
  const sim::ObjectInstance& pivot_object = task.scene.objects[*pivot_index];
  const Eigen::Vector3d p_R_pivot = pivot_object.X_RO.translation();
  const Eigen::Matrix3d R_yaw =
      geometry::ExpSO3(Eigen::Vector3d(0.0, 0.0, p.yaw_rad)).toRotationMatrix();
  const Eigen::Matrix3d R_tilt =
      (Eigen::AngleAxisd(p.tilt_rad.y(), Eigen::Vector3d::UnitY()) *
       Eigen::AngleAxisd(p.tilt_rad.x(), Eigen::Vector3d::UnitX()))
          .toRotationMatrix();
  // 6dof+: the objects lie on a support whose top face passes through the pivot; it is raised
  // until the top face's lowest corner is at the table, so that nothing dips into the table.
  const Eigen::Matrix3d R_support = R_tilt * R_yaw * pivot_object.X_RO.rotation().toRotationMatrix();
  SupportTop support_top = SupportTopFor(pivot_object.object, clutter);
  if ((task.randomization.support_top_size_m.array() > 0.0).all()) {
    support_top.center_O = task.randomization.support_top_center_O;
    support_top.size_m = task.randomization.support_top_size_m;
  }
  const Eigen::Vector2d support_half = 0.5 * support_top.size_m;
  const Eigen::Vector3d support_center_S(support_top.center_O.x(), support_top.center_O.y(), 0.0);
  double lift_m = 0.0;
  if (condition == Condition::k6DofPlus) {
    for (double sx : {-1.0, 1.0}) {
      for (double sy : {-1.0, 1.0}) {
        const Eigen::Vector3d corner =
            R_support * (support_center_S +
                         Eigen::Vector3d(sx * support_half.x(), sy * support_half.y(), 0.0));
        lift_m = std::max(lift_m, -corner.z());
      }
    }
    // A part of the object beyond a small top (RandomizationSpec::support_top) must clear the
    // table too.
    const bool own_top = (task.randomization.support_top_size_m.array() > 0.0).all();
    for (const GeomBox& b : own_top ? ObjectBoxes(pivot_object.object) : std::vector<GeomBox>{}) {
      for (double sx : {-1.0, 1.0}) {
        for (double sy : {-1.0, 1.0}) {
          for (double sz : {-1.0, 1.0}) {
            const Eigen::Vector3d corner =
                R_support * (b.center_O + Eigen::Vector3d(sx, sy, sz).cwiseProduct(b.half));
            lift_m = std::max(lift_m, -corner.z());
          }
        }
      }
    }
  }
  // The moved objects turn together about the vertical through the task object's origin (and
  // tilt about its origin), then shift in the table plane (and up onto the support).
  auto motion_for = [&](const Eigen::Vector2d& offset_m) {
    return Pose::FromTranslation(p_R_pivot + Eigen::Vector3d(offset_m.x(), offset_m.y(), lift_m)) *
           Pose(R_tilt * R_yaw, Eigen::Vector3d::Zero()) * Pose::FromTranslation(-p_R_pivot);
  };
  if (condition == Condition::k6DofPlus && !task.randomization.support_keep_clear.empty()) {
    // The support's top projected on the table, for the objects moved by `offset_m`.
    auto top_corners_R = [&](const Eigen::Vector2d& offset_m) {
      const Pose X_R_top(Eigen::Quaterniond(R_support),
                         (motion_for(offset_m) * pivot_object.X_RO).translation() +
                             R_support * support_center_S);
      std::vector<Eigen::Vector2d> corners;
      constexpr double kSigns[4][2] = {{-1.0, -1.0}, {1.0, -1.0}, {1.0, 1.0}, {-1.0, 1.0}};
      for (const auto& [sx, sy] : kSigns) {
        corners.push_back((X_R_top * Eigen::Vector3d(sx * support_half.x(),
                                                     sy * support_half.y(), 0.0))
                              .head<2>());
      }
      return corners;
    };
    constexpr double kStepM = 0.005;
    constexpr int kMaxSteps = 80;  // 40 cm
    const Eigen::Vector2d requested = p.offset_m;
    int steps = 0;
    for (; steps < kMaxSteps; ++steps) {
      const std::vector<Eigen::Vector2d> corners = top_corners_R(p.offset_m);
      Eigen::Vector2d push = Eigen::Vector2d::Zero();
      for (const RandomizationSpec::KeepClear& k : task.randomization.support_keep_clear) {
        if (DistanceToConvexPolygon(k.center_R, corners) >= k.radius_m) continue;
        Eigen::Vector2d centre = Eigen::Vector2d::Zero();
        for (const Eigen::Vector2d& c : corners) centre += 0.25 * c;
        const Eigen::Vector2d away = centre - k.center_R;
        push += away.norm() > 1e-9 ? away.normalized() : Eigen::Vector2d::UnitX();
      }
      if (push.isZero()) break;
      p.offset_m += kStepM * push.normalized();
    }
    if (steps > 0) {
      std::ostringstream why;
      why << "6dof+: the support was moved " << std::fixed << std::setprecision(1)
          << 1e3 * (p.offset_m - requested).norm()
          << " mm with the objects to leave the task's support_keep_clear table free"
          << (steps == kMaxSteps ? " (still not clear after 40 cm)" : "") << "; ";
      p.note += why.str();
    }
  }
  const Pose X_R_motion = motion_for(p.offset_m);
  for (const std::string& name : task.randomization.objects) {
    const auto index = task.scene.FindObject(name);
    if (!index) throw std::invalid_argument("randomized object '" + name + "' not in the scene");
    p.X_RO[name] = X_R_motion * task.scene.objects[*index].X_RO;
  }
  p.X_R_motion = X_R_motion;
  if (condition == Condition::k4Dof) return p;
  // The + conditions build their world with the objects already at the test poses (the
  // support and the clutter are arranged around them; see MakeTestWorld).
  for (const auto& [name, X_RO] : p.X_RO) p.scene.objects[*task.scene.FindObject(name)].X_RO = X_RO;

  SplitMix64 colour_rng{seed ^ 0xBB67AE8584CAA73Bull};  // The lights' colours' own stream.
  ChangeLooks(clutter, extra, colour_rng, &p.scene);
  if (condition == Condition::k6DofPlus) {
    const Pose X_R_top(Eigen::Quaterniond(R_support),
                       p.X_RO.at(task.task_object).translation() + R_support * support_center_S);
    p.support = "tilt_support";
    p.scene.objects.push_back(SupportInstance(p.support, X_R_top, 2.0 * support_half, extra.Next()));
  }
  AddDistractors(task, clutter, extra, &p);
  AddOccluder(task, clutter, extra, &p);
  return p;
}

void ApplyTestPlacement(sim::World& world, const TestPlacement& placement) {
  // Contacts between the placed objects and the table reach equilibrium in well under 0.3 s.
  constexpr double kSettleS = 0.3;
  for (const auto& [name, X_RO] : placement.X_RO) world.SetObjectPose(name, X_RO);
  world.Advance(kSettleS);
}

std::unique_ptr<sim::World> MakeTestWorld(const TaskSpec& task, TestPlacement* placement,
                                          const sim::WorldOptions& options, Pose* X_RO_demo,
                                          const ClutterOptions& /*clutter*/) {
  if (placement->condition == Condition::k4Dof) {
    // As the demonstration's world was made, then the objects moved: the demo pose is the
    // settled one, exactly as in the demo's world (the simulation is deterministic).
    std::unique_ptr<sim::World> world = MakeWorld(task, options);
    *X_RO_demo = world->ObjectPose(task.task_object);
    ApplyTestPlacement(*world, *placement);
    return world;
  }
  // The support and the clutter sit where the objects lay in the demo, so the objects cannot
  // settle there first: they are built at their test poses, and the demo pose is the settled
  // test pose moved back by the placement's motion. It differs from the demo world's settled
  // pose by the difference of two settlings on a flat surface (docs/tasks.md measures it).
  auto world = std::make_unique<sim::World>(robot::DefaultRobotDescription(), placement->scene, options);
  PrepareWorld(*world, task);
  *X_RO_demo = placement->X_R_motion.inverse() * world->ObjectPose(task.task_object);
  for (const std::string& name : placement->distractors) {
    placement->X_R_clutter[name] = world->ObjectPose(name);
  }
  if (!placement->occluder.empty()) {
    placement->X_R_clutter[placement->occluder] = world->ObjectPose(placement->occluder);
  }
  return world;
}

Pose TrueTestBottleneck(const Pose& X_RO_demo, const Pose& X_RO_test, const Pose& X_RB) {
  const Pose dX_RO = X_RO_test * X_RO_demo.inverse();  // Eq. 1.
  return dX_RO * X_RB;
}

}  // namespace odil::tasks
