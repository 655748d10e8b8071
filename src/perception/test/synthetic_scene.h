#pragma once
// A small synthetic RGB-D scene for the perception tests (segmenter_test.cc,
// global_registration_test.cc, tilted_support_test.cc): boxes on a table, ray cast
// analytically into a pinhole camera. No simulator, no GPU.
//
// Conventions:
// - Frames: W is the world, z up, the table is the plane z_W = 0 (infinite, drawn where the
//   camera sees it from above). C is the camera's OpenCV optical frame (x right, y down,
//   z forward). B is a box's centre frame, its faces at +-half along B's axes. Poses are
//   named X_AB (B in A), as elsewhere in odil.
// - Units: metres and radians; depth is z in C (not the range along the ray), 0 = no hit.
// - Images: TestIntrinsics() (640 x 480, f = 600 px); rgb is CV_8UC3 stored in RGB order,
//   depth CV_32FC1; labels CV_32SC1 with the box index per pixel, -1 for table/nothing.
// - Noise: white Gaussian depth noise of SynthScene::depth_sigma_m on every hit pixel, from a
//   std::mt19937_64 seeded by Render()'s `seed` and drawn in row-major order, so that a scene
//   and a seed always give the same frame. Colours are noise-free.
// - Textures: per box, FaceTexture::kHashedCells (1.5 cm cells whose brightness hashes the
//   cell, the face and SynthBox::texture; texture 0 = plain colour) or FaceTexture::kChecker
//   (a regular 1.5 cm two-shade checker; SynthBox::texture is not used).

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <opencv2/core.hpp>
#include <random>
#include <utility>
#include <vector>

#include "odil/camera/intrinsics.h"
#include "odil/camera/rgbd_frame.h"
#include "odil/geometry/pose.h"
#include "odil/geometry/so3.h"

namespace odil::perception::test {

enum class FaceTexture {
  kHashedCells,  // Cells of hashed brightness: no face looks like itself turned by 180°.
  kChecker,      // A regular checker (segmenter_test.cc's boxes).
};

struct SynthBox {
  geometry::Pose X_WB;                     // Box centre frame in the world W.
  Eigen::Vector3d half{0.06, 0.04, 0.03};  // Half extents (m).
  std::array<cv::Vec3b, 6> faces;          // RGB of the +x, -x, +y, -y, +z, -z faces.
  std::uint32_t texture = 1;               // Seed of the kHashedCells texture; 0 = plain colour.
  FaceTexture pattern = FaceTexture::kHashedCells;
};

struct SynthScene {
  geometry::Pose X_WC;  // Camera (OpenCV optical frame) in W.
  camera::Intrinsics K;
  std::vector<SynthBox> boxes;
  double depth_sigma_m = 0.0005;  // White depth noise, seeded.
  bool table = true;
};

inline camera::Intrinsics TestIntrinsics() {
  camera::Intrinsics K;
  K.width = 640;
  K.height = 480;
  K.fx = K.fy = 600.0;
  K.cx = 319.5;
  K.cy = 239.5;
  return K;
}

// Camera at `eye` looking at `target`, W's z up; OpenCV axes (x right, y down, z forward).
inline geometry::Pose LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target) {
  const Eigen::Vector3d z = (target - eye).normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d R;
  R << x, y, z;
  return geometry::Pose(R, eye);
}

// The global camera's view: 0.93 m from W's origin, 36° down.
inline geometry::Pose ObliqueView() {
  return LookAt(Eigen::Vector3d(0.75, 0.0, 0.55), Eigen::Vector3d::Zero());
}

// A scene with TestIntrinsics(), the table and no boxes.
inline SynthScene BaseScene(const geometry::Pose& X_WC = ObliqueView()) {
  SynthScene s;
  s.K = TestIntrinsics();
  s.X_WC = X_WC;
  return s;
}

// kHashedCells: 1.5 cm cells whose brightness (40-100 % of the face colour) is a hash of the
// cell and the seed, so that no face looks like itself turned by 180° (a regular checker
// would). Seed 0: the plain face colour.
inline cv::Vec3b FaceColor(const cv::Vec3b& base, const Eigen::Vector3d& p_B, int face,
                           std::uint32_t seed) {
  if (seed == 0) return base;
  const int axis_a = face / 2 == 0 ? 1 : 0;
  const int axis_b = face / 2 == 2 ? 1 : 2;
  constexpr double kCell = 0.015;
  const auto ia =
      static_cast<std::uint32_t>(static_cast<int>(std::floor(p_B[axis_a] / kCell)) + 64);
  const auto ib =
      static_cast<std::uint32_t>(static_cast<int>(std::floor(p_B[axis_b] / kCell)) + 64);
  std::uint32_t h = ia * 73856093u ^ ib * 19349663u ^ static_cast<std::uint32_t>(face) * 83492791u ^
                    seed * 2654435761u;
  h ^= h >> 13;
  h *= 0x5bd1e995u;
  h ^= h >> 15;
  const double gain = 0.4 + 0.6 * static_cast<double>(h % 1000u) / 999.0;
  return cv::Vec3b(static_cast<uchar>(base[0] * gain), static_cast<uchar>(base[1] * gain),
                   static_cast<uchar>(base[2] * gain));
}

// kChecker: 1.5 cm checker cells alternating the face colour and a darker shade.
inline cv::Vec3b CheckerFaceColor(const cv::Vec3b& base, const Eigen::Vector3d& p_B, int face) {
  const int axis_a = face / 2 == 0 ? 1 : 0;
  const int axis_b = face / 2 == 2 ? 1 : 2;
  constexpr double kCell = 0.015;
  const int parity =
      static_cast<int>(std::floor(p_B[axis_a] / kCell) + std::floor(p_B[axis_b] / kCell)) & 1;
  const double gain = parity ? 1.0 : 0.6;
  return cv::Vec3b(static_cast<uchar>(base[0] * gain), static_cast<uchar>(base[1] * gain),
                   static_cast<uchar>(base[2] * gain));
}

// The colour of `box`'s face `face` (0-5 as SynthBox::faces) at p_B, by its pattern.
inline cv::Vec3b BoxColor(const SynthBox& box, const Eigen::Vector3d& p_B, int face) {
  const cv::Vec3b& base = box.faces[static_cast<std::size_t>(face)];
  if (box.pattern == FaceTexture::kChecker) return CheckerFaceColor(base, p_B, face);
  return FaceColor(base, p_B, face, box.texture);
}

// Renders the scene; labels (CV_32SC1) holds the box index per pixel, -1 for table/nothing.
inline camera::RgbdFrame Render(const SynthScene& scene, cv::Mat* labels, std::uint64_t seed = 1) {
  const camera::Intrinsics& K = scene.K;
  camera::RgbdFrame frame = camera::MakeFrame(K);
  if (labels != nullptr) *labels = cv::Mat(K.height, K.width, CV_32SC1, cv::Scalar(-1));
  const geometry::Pose X_CW = scene.X_WC.inverse();
  std::vector<geometry::Pose> X_BC;
  for (const SynthBox& b : scene.boxes) X_BC.push_back(b.X_WB.inverse() * scene.X_WC);
  const Eigen::Vector3d n_C = X_CW.rotation_matrix().col(2);  // W's z in C.
  const double plane_offset = scene.X_WC.translation().z();   // Height of the camera.
  std::mt19937_64 rng(seed);
  std::normal_distribution<float> noise(0.0f, static_cast<float>(scene.depth_sigma_m));
  for (int v = 0; v < K.height; ++v) {
    for (int u = 0; u < K.width; ++u) {
      const Eigen::Vector3d d((u - K.cx) / K.fx, (v - K.cy) / K.fy, 1.0);  // z = 1: t = depth
      double best_t = std::numeric_limits<double>::infinity();
      cv::Vec3b color(0, 0, 0);
      int label = -1;
      if (scene.table) {
        const double nd = n_C.dot(d);
        if (nd < -1e-9) {
          const double t = plane_offset / -nd;
          const Eigen::Vector3d p_W = scene.X_WC * (t * d);
          best_t = t;
          // Wood-ish table with faint stripes.
          const uchar stripe = static_cast<uchar>(10.0 * std::sin(p_W.x() * 150.0));
          color = cv::Vec3b(150 + stripe, 110 + stripe, 70);
        }
      }
      for (std::size_t i = 0; i < scene.boxes.size(); ++i) {
        const Eigen::Vector3d o = X_BC[i].translation();
        const Eigen::Vector3d dir = X_BC[i].rotation_matrix() * d;
        const Eigen::Vector3d& h = scene.boxes[i].half;
        double t_near = -std::numeric_limits<double>::infinity();
        double t_far = std::numeric_limits<double>::infinity();
        int face = -1;
        for (int a = 0; a < 3; ++a) {
          if (std::abs(dir[a]) < 1e-12) {
            if (std::abs(o[a]) > h[a]) t_near = std::numeric_limits<double>::infinity();
            continue;
          }
          double t1 = (-h[a] - o[a]) / dir[a], t2 = (h[a] - o[a]) / dir[a];
          int f1 = 2 * a + 1, f2 = 2 * a;  // Entering through -a or +a.
          if (t1 > t2) {
            std::swap(t1, t2);
            std::swap(f1, f2);
          }
          if (t1 > t_near) {
            t_near = t1;
            face = f1;
          }
          t_far = std::min(t_far, t2);
        }
        if (t_near <= t_far && t_near > 0.0 && t_near < best_t) {
          best_t = t_near;
          color = BoxColor(scene.boxes[i], o + t_near * dir, face);
          label = static_cast<int>(i);
        }
      }
      if (std::isfinite(best_t)) {
        frame.depth_m.at<float>(v, u) = static_cast<float>(best_t) + noise(rng);
        frame.rgb.at<cv::Vec3b>(v, u) = color;
        if (labels != nullptr) labels->at<int>(v, u) = label;
      }
    }
  }
  return frame;
}

// The pixels of box `index` in Render()'s labels (CV_8UC1, 255 = the box).
inline cv::Mat LabelMask(const cv::Mat& labels, int index) {
  cv::Mat m = labels == index;
  return m;
}

// Intersection over union of two masks (non-zero = in); 0 when both are empty.
inline double IoU(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat inter, uni;
  cv::bitwise_and(a > 0, b > 0, inter);
  cv::bitwise_or(a > 0, b > 0, uni);
  const int n = cv::countNonZero(uni);
  return n == 0 ? 0.0 : static_cast<double>(cv::countNonZero(inter)) / n;
}

// The task object of the registration tests (the sim's textured box, 14 x 10 x 8 cm): a
// different colour on every face, so that its 180° turn is visible in colour; kHashedCells
// with seed 1.
inline SynthBox TaskBox(const geometry::Pose& X_WB) {
  SynthBox b;
  b.half = Eigen::Vector3d(0.07, 0.05, 0.04);
  b.X_WB = X_WB;
  b.faces = {cv::Vec3b(220, 40, 40),  cv::Vec3b(40, 200, 60),  cv::Vec3b(50, 60, 220),
             cv::Vec3b(230, 210, 40), cv::Vec3b(200, 60, 200), cv::Vec3b(40, 200, 210)};
  return b;
}
// The task box standing on the table at (x, y), turned by `yaw` about W's z.
inline SynthBox TaskBox(double x, double y, double yaw) {
  return TaskBox(geometry::Pose(geometry::RotZ(yaw), Eigen::Vector3d(x, y, 0.04)));
}

// A rendered frame with the task object's ground truth.
struct View {
  camera::RgbdFrame frame;
  cv::Mat mask;         // The task box's rendered pixels.
  geometry::Pose X_CO;  // The task box's centre frame in the camera.
};

// Renders `boxes` on the table from X_WC; the task box is boxes[task].
inline View RenderView(const std::vector<SynthBox>& boxes, int task, std::uint64_t seed,
                       const geometry::Pose& X_WC = ObliqueView()) {
  SynthScene s = BaseScene(X_WC);
  s.boxes = boxes;
  View v;
  cv::Mat labels;
  v.frame = Render(s, &labels, seed);
  v.mask = LabelMask(labels, task);
  v.X_CO = s.X_WC.inverse() * boxes[static_cast<std::size_t>(task)].X_WB;
  return v;
}

// Error at the object of the estimate dX_CgO X_CO_demo against X_CO_live: what Eq. (2) passes
// on to the bottleneck (dX_CgO's own translation mixes in the rotation error times the ~1 m
// lever arm from the camera).
struct ObjectError {
  double translation_m;
  double rotation_rad;
};
inline ObjectError ErrorAtObject(const geometry::Pose& dX_CgO, const View& demo, const View& live) {
  const geometry::Pose estimate = dX_CgO * demo.X_CO;
  return {geometry::TranslationDistance(estimate, live.X_CO),
          geometry::RotationDistance(estimate, live.X_CO)};
}

}  // namespace odil::perception::test
