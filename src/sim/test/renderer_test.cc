#include "odil/sim/renderer.h"

#include <gtest/gtest.h>
#include <mujoco/mujoco.h>
#include <unistd.h>

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <memory>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "odil/sim/gl_context.h"

namespace odil::sim {
namespace {

// Tolerances, each about 10x the residual measured on llvmpipe (Mesa 22, EGL and OSMesa), and
// well under what a wrong convention would give.
// Depth: a 24-bit depth buffer with znear = 0.02 m quantises z at 1 m to ~3 um; the measured
// worst pixel error is 1.8e-5 m (oblique camera). The requirement is 1 mm; 1e-4 m keeps ~6x margin
// and still catches a wrong znear/zfar (centimetres off) or a linear-depth assumption.
constexpr double kDepthTolerance = 1e-4;  // m
// A silhouette pixel whose centre lies within this distance of the analytic edge may go either
// way (rasterisation rule, tessellation of the sphere: 28 slices put the polygon up to 0.2 px
// inside a 30 px circle); every pixel further from the edge must be exactly classified.
constexpr double kEdgeBandPx = 1.0;
// Centroid of a rendered sphere vs the centroid of its analytic pixel mask: measured < 1e-4 px
// (the masks agree pixel for pixel with 64 slices). 0.05 px leaves room for tessellation, while a
// half-pixel principal-point error, or rendering from one stereo eye (ipd/2 = 34 mm, ~9 px
// here), fails.
constexpr double kCentroidTolerancePx = 0.05;
// Rendered vs analytic pixel count of a box face, as a fraction of its perimeter (px): measured
// 0; pixels whose centre lies on an edge may go either way.
constexpr double kCountToleranceOfPerimeter = 0.05;

constexpr double kPi = 3.14159265358979323846;

struct ModelDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
};
struct DataDeleter {
  void operator()(mjData* d) const { mj_deleteData(d); }
};

// A model and its forwarded data, from inline MJCF written to a temporary file.
struct Scene {
  std::unique_ptr<mjModel, ModelDeleter> model;
  std::unique_ptr<mjData, DataDeleter> data;
  const mjModel* m() const { return model.get(); }
  const mjData* d() const { return data.get(); }
  int geom(const char* name) const {
    const int id = mj_name2id(model.get(), mjOBJ_GEOM, name);
    EXPECT_GE(id, 0) << name;
    return id;
  }
};

Scene LoadScene(const std::string& xml) {
  static int counter = 0;
  const std::string path = ::testing::TempDir() + "/odil_renderer_test_" +
                           std::to_string(::getpid()) + "_" + std::to_string(counter++) + ".xml";
  std::ofstream(path) << xml;
  char error[1000] = "";
  Scene scene;
  scene.model.reset(mj_loadXML(path.c_str(), nullptr, error, sizeof(error)));
  std::remove(path.c_str());
  if (scene.model == nullptr) throw std::runtime_error("mj_loadXML: " + std::string(error));
  scene.data.reset(mj_makeData(scene.model.get()));
  mj_forward(scene.model.get(), scene.data.get());
  return scene;
}

// A camera at world height `height` looking straight down (MuJoCo cameras look along -z, so the
// identity orientation does), above whatever `bodies` holds. extent = 1 with <map znear="0.02"
// zfar="50"> puts the clipping planes at 0.02 m and 50 m.
std::string DownCameraXml(double height, const std::string& bodies, double fovy_deg = 45.0,
                          const std::string& visual = "") {
  std::ostringstream os;
  os << "<mujoco><statistic extent=\"1\" center=\"0 0 0\"/>"
     << "<visual><map znear=\"0.02\" zfar=\"50\"/>" << visual << "</visual>"
     << "<worldbody><camera name=\"cam\" pos=\"0 0 " << height << "\" fovy=\"" << fovy_deg << "\"/>"
     << bodies << "</worldbody></mujoco>";
  return os.str();
}

// Ray through pixel (u, v) in the camera frame (MuJoCo: x right, y up, looking along -z), scaled
// so that its optical-axis component is 1: a point at depth z along it is z * ray.
Eigen::Vector3d PixelRay(const RenderIntrinsics& K, double u, double v) {
  return Eigen::Vector3d((u - K.cx) / K.fx, -(v - K.cy) / K.fy, -1.0);
}

// Camera 0's pose in the world from the forwarded data.
void CameraPose(const Scene& s, int cam, Eigen::Matrix3d* R_WC, Eigen::Vector3d* p_WC) {
  for (int i = 0; i < 3; ++i) {
    (*p_WC)(i) = s.d()->cam_xpos[3 * cam + i];
    for (int j = 0; j < 3; ++j) (*R_WC)(i, j) = s.d()->cam_xmat[9 * cam + 3 * i + j];
  }
}

double MaxDepthErrorOnPlane(const Scene& s, const RenderedImages& images, const RenderIntrinsics& K,
                            const Eigen::Vector3d& n_W, const Eigen::Vector3d& p_WP,
                            int* valid_px) {
  Eigen::Matrix3d R_WC;
  Eigen::Vector3d p_WC;
  CameraPose(s, 0, &R_WC, &p_WC);
  double worst = 0.0;
  *valid_px = 0;
  for (int v = 0; v < images.depth_m.rows; ++v) {
    for (int u = 0; u < images.depth_m.cols; ++u) {
      const Eigen::Vector3d ray_W = R_WC * PixelRay(K, u, v);
      // p_WC + z ray_W lies on the plane n . (p - p_WP) = 0.
      const double z = n_W.dot(p_WP - p_WC) / n_W.dot(ray_W);
      const float rendered = images.depth_m.at<float>(v, u);
      if (rendered <= 0.0f) {
        ADD_FAILURE() << "no depth at pixel (" << u << ", " << v << "), expected " << z;
        return 1e9;
      }
      ++*valid_px;
      worst = std::max(worst, std::abs(rendered - z));
    }
  }
  return worst;
}

TEST(GlContext, CreatesAContextWithAKnownBackend) {
  std::string error;
  std::unique_ptr<GlContext> context = GlContext::Create(&error);
  ASSERT_NE(context, nullptr) << error;
  EXPECT_TRUE(context->backend() == "egl" || context->backend() == "osmesa") << context->backend();
  EXPECT_TRUE(context->IsCurrent());
  EXPECT_NE(context->GetProcAddress("glGetIntegerv"), nullptr);
  const std::string description = context->Description();
  EXPECT_NE(description.find(context->backend() + ": "), std::string::npos) << description;
  std::printf("GL context: %s\n", description.c_str());
}

TEST(GlContext, TwoContextsSwitchOnOneThread) {
  std::string error;
  std::unique_ptr<GlContext> a = GlContext::Create(&error);
  ASSERT_NE(a, nullptr) << error;
  std::unique_ptr<GlContext> b = GlContext::Create(&error);
  ASSERT_NE(b, nullptr) << error;
  EXPECT_TRUE(b->IsCurrent());
  EXPECT_FALSE(a->IsCurrent());
  a->MakeCurrent();
  EXPECT_TRUE(a->IsCurrent());
  EXPECT_FALSE(b->IsCurrent());
}

TEST(GlContext, ForcingAnotherBackendThanTheProcessUsesFails) {
  std::string error;
  std::unique_ptr<GlContext> first = GlContext::Create(&error);
  ASSERT_NE(first, nullptr) << error;
  const char* previous = std::getenv("ODIL_GL");
  const std::string saved = previous != nullptr ? previous : "";
  const std::string other = first->backend() == "egl" ? "osmesa" : "egl";
  ::setenv("ODIL_GL", other.c_str(), 1);
  std::unique_ptr<GlContext> second = GlContext::Create(&error);
  if (previous != nullptr) {
    ::setenv("ODIL_GL", saved.c_str(), 1);
  } else {
    ::unsetenv("ODIL_GL");
  }
  EXPECT_EQ(second, nullptr);
  EXPECT_NE(error.find("already uses the " + first->backend()), std::string::npos) << error;
}

TEST(RenderOptions, ValidateRejectsOutOfRangeFields) {
  RenderOptions options;
  EXPECT_NO_THROW(options.Validate());
  options.msaa_samples = -1;
  EXPECT_THROW(options.Validate(), std::invalid_argument);
  options = RenderOptions{};
  options.offscreen_width = -5;
  EXPECT_THROW(options.Validate(), std::invalid_argument);
  options = RenderOptions{};
  options.max_scene_geoms = 0;
  try {
    options.Validate();
    ADD_FAILURE() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("max_scene_geoms"), std::string::npos) << e.what();
  }
}

// A plane perpendicular to the optical axis: depth is the same at every pixel.
TEST(RenderDepth, PerpendicularPlaneIsAtItsDistanceEverywhere) {
  for (const double distance : {0.4, 1.0}) {
    const Scene s = LoadScene(
        DownCameraXml(distance, "<geom name=\"floor\" type=\"plane\" size=\"20 20 0.1\"/>"));
    Renderer renderer(s.m());
    const RenderRequest request{0, 320, 240, false, true, false};
    const RenderedImages images = renderer.Render(s.d(), request);
    ASSERT_EQ(images.depth_m.type(), CV_32FC1);
    ASSERT_EQ(images.depth_m.rows, 240);
    ASSERT_EQ(images.depth_m.cols, 320);
    EXPECT_TRUE(images.rgb.empty());
    EXPECT_TRUE(images.segmentation.empty());
    double min_z = 0.0, max_z = 0.0;
    cv::minMaxLoc(images.depth_m, &min_z, &max_z);
    EXPECT_NEAR(min_z, distance, kDepthTolerance) << "distance " << distance;
    EXPECT_NEAR(max_z, distance, kDepthTolerance) << "distance " << distance;
    std::printf("plane at %.2f m: depth in [%.7f, %.7f] m\n", distance, min_z, max_z);
  }
}

// The same for a large box face, which MuJoCo draws with a different display list than a plane.
TEST(RenderDepth, BoxFaceIsAtItsDistanceEverywhere) {
  const double distance = 0.4;
  const Scene s = LoadScene(DownCameraXml(
      distance + 0.1, "<geom name=\"slab\" type=\"box\" size=\"3 3 0.1\" pos=\"0 0 0\"/>"));
  Renderer renderer(s.m());
  const RenderedImages images = renderer.Render(s.d(), {0, 160, 120, false, true, false});
  double min_z = 0.0, max_z = 0.0;
  cv::minMaxLoc(images.depth_m, &min_z, &max_z);
  EXPECT_NEAR(min_z, distance, kDepthTolerance);
  EXPECT_NEAR(max_z, distance, kDepthTolerance);
}

// A tilted plane: depth varies per pixel as the pinhole model says, which pins fy, cx, cy and
// the row order (a flipped image mirrors the depth ramp).
TEST(RenderDepth, TiltedPlaneMatchesPinholeModelPerPixel) {
  for (const double tilt_deg : {30.0, -20.0}) {
    std::ostringstream body;
    body << "<body name=\"tilted\" euler=\"" << tilt_deg << " 10 0\">"
         << "<geom name=\"plane\" type=\"plane\" size=\"20 20 0.1\"/></body>";
    const Scene s = LoadScene(DownCameraXml(1.0, body.str(), 50.0));
    Renderer renderer(s.m());
    const int width = 321;  // Odd: rows are not 4-byte aligned, and cx is a pixel centre.
    const int height = 240;
    const RenderedImages images = renderer.Render(s.d(), {0, width, height, true, true, true});
    const int plane = s.geom("plane");
    // Every pixel sees the plane: with 3-byte pixels an odd width also checks the row packing.
    EXPECT_EQ(cv::countNonZero(images.segmentation != plane), 0);
    Eigen::Vector3d n_W, p_WP;
    for (int i = 0; i < 3; ++i) {
      n_W(i) = s.d()->geom_xmat[9 * plane + 3 * i + 2];  // The plane's normal is its local z.
      p_WP(i) = s.d()->geom_xpos[3 * plane + i];
    }
    int valid = 0;
    const double worst =
        MaxDepthErrorOnPlane(s, images, renderer.intrinsics(0, width, height), n_W, p_WP, &valid);
    EXPECT_EQ(valid, width * height);
    EXPECT_LT(worst, kDepthTolerance) << "tilt " << tilt_deg << " deg";
    double min_z = 0.0, max_z = 0.0;
    cv::minMaxLoc(images.depth_m, &min_z, &max_z);
    std::printf("tilted plane %+.0f deg: depth %.3f..%.3f m, worst error %.2e m\n", tilt_deg, min_z,
                max_z, worst);
  }
}

// A rotated camera (looking 45 deg down towards +y) over a floor: pins the camera frame
// convention (optical axis = -z of cam_xmat, image up = +y) together with the intrinsics.
TEST(RenderDepth, ObliqueCameraOverFloorMatchesPinholeModel) {
  const Scene s = LoadScene(
      "<mujoco><statistic extent=\"1\" center=\"0 0 0\"/><visual><map znear=\"0.02\" "
      "zfar=\"50\"/></visual><worldbody>"
      "<camera pos=\"0.1 -1 1\" xyaxes=\"1 0 0 0 0.70710678 0.70710678\" fovy=\"45\"/>"
      "<geom name=\"floor\" type=\"plane\" size=\"20 20 0.1\"/></worldbody></mujoco>");
  Renderer renderer(s.m());
  const int width = 320, height = 240;
  const RenderedImages images = renderer.Render(s.d(), {0, width, height, false, true, true});
  int valid = 0;
  const double worst =
      MaxDepthErrorOnPlane(s, images, renderer.intrinsics(0, width, height),
                           Eigen::Vector3d::UnitZ(), Eigen::Vector3d::Zero(), &valid);
  EXPECT_EQ(valid, width * height);
  EXPECT_LT(worst, kDepthTolerance);
  // Nearer at the bottom of the image (looking down), farther at the top.
  EXPECT_LT(images.depth_m.at<float>(height - 1, width / 2),
            images.depth_m.at<float>(0, width / 2));
  std::printf("oblique camera over floor: worst depth error %.2e m\n", worst);
}

TEST(RenderDepth, NothingHitIsZeroAndBeyondZfarIsZero) {
  // A box 60 m away lies beyond zfar = 50 m; the near box covers the image centre only.
  const Scene s = LoadScene(
      DownCameraXml(1.0,
                    "<geom name=\"near\" type=\"box\" size=\"0.05 0.05 0.05\"/>"
                    "<geom name=\"far\" type=\"box\" size=\"100 100 1\" pos=\"0 0 -60\"/>"));
  Renderer renderer(s.m());
  const RenderedImages images = renderer.Render(s.d(), {0, 200, 100, false, true, true});
  EXPECT_NEAR(images.depth_m.at<float>(50, 100), 0.95, kDepthTolerance);
  EXPECT_EQ(images.depth_m.at<float>(0, 0), 0.0f);
  EXPECT_EQ(images.segmentation.at<int>(0, 0), -1);
  EXPECT_EQ(images.segmentation.at<int>(50, 100), s.geom("near"));
}

// Pixels whose centre is inside a box's projected top face (a rectangle for a box centred under
// a downward camera: its sides are hidden behind the top).
struct Rect {
  double u0, u1, v0, v1;
  // Signed distance (px) of (u, v) from the rectangle's edge: > 0 inside.
  double Inside(double u, double v) const {
    return std::min(std::min(u - u0, u1 - u), std::min(v - v0, v1 - v));
  }
};

Rect ProjectTopFace(const RenderIntrinsics& K, double cx_m, double cy_m, double half_x,
                    double half_y, double depth) {
  // Camera x = world x, camera y = world y (identity orientation); image v grows downwards.
  return Rect{K.cx + K.fx * (cx_m - half_x) / depth, K.cx + K.fx * (cx_m + half_x) / depth,
              K.cy - K.fy * (cy_m + half_y) / depth, K.cy - K.fy * (cy_m - half_y) / depth};
}

// Signed distance (px, > 0 inside) of pixel (u, v) from the silhouette of a sphere, along the
// image plane: the ray's distance to the centre vs the radius, scaled to pixels at that depth.
double SphereInside(const RenderIntrinsics& K, const Eigen::Vector3d& c_C, double radius, double u,
                    double v) {
  const Eigen::Vector3d ray = PixelRay(K, u, v).normalized();
  const double along = c_C.dot(ray);
  const double off_axis = (c_C - along * ray).norm();
  return (radius - off_axis) * K.fy / along;
}

TEST(RenderSegmentation, BoxFillsItsProjectedRectangle) {
  const Scene s = LoadScene(DownCameraXml(
      1.0, "<geom name=\"box\" type=\"box\" size=\"0.2 0.1 0.05\" pos=\"0.03 -0.02 0\"/>"));
  Renderer renderer(s.m());
  const int width = 640, height = 480;
  const RenderedImages images = renderer.Render(s.d(), {0, width, height, false, false, true});
  ASSERT_EQ(images.segmentation.type(), CV_32SC1);
  EXPECT_TRUE(images.depth_m.empty());
  EXPECT_EQ(images.segmentation_unmatched_px, 0);
  const int box = s.geom("box");
  const Rect r = ProjectTopFace(renderer.intrinsics(0, width, height), 0.03, -0.02, 0.2, 0.1, 0.95);
  int box_px = 0, analytic_px = 0, misclassified = 0;
  for (int v = 0; v < height; ++v) {
    for (int u = 0; u < width; ++u) {
      const int id = images.segmentation.at<int>(v, u);
      const double inside = r.Inside(u, v);
      box_px += id == box;
      analytic_px += inside > 0.0;
      if (id != box && id != -1) ++misclassified;
      if (inside > kEdgeBandPx && id != box) ++misclassified;
      if (inside < -kEdgeBandPx && id != -1) ++misclassified;
    }
  }
  EXPECT_EQ(misclassified, 0);
  // The count can differ from the analytic one only along the perimeter band.
  const double perimeter_px = 2.0 * ((r.u1 - r.u0) + (r.v1 - r.v0));
  EXPECT_LE(std::abs(box_px - analytic_px), kCountToleranceOfPerimeter * perimeter_px);
  std::printf("box: %d px rendered, %d px analytic (perimeter %.0f px)\n", box_px, analytic_px,
              perimeter_px);
}

const char* kTwoObjects =
    "<geom name=\"box\" type=\"box\" size=\"0.15 0.1 0.05\" pos=\"-0.12 0 0\" rgba=\"0 0 1 1\"/>"
    "<geom name=\"ball\" type=\"sphere\" size=\"0.07\" pos=\"0.1 0.05 0.1\" rgba=\"0 1 0 1\"/>"
    "<body name=\"other\" pos=\"5 5 0\"><geom name=\"offscreen\" type=\"sphere\" size=\"0.1\"/>"
    "</body>";

// Two objects that overlap in the image, with MSAA on for RGB. Segmentation and depth must come
// from the unsampled pass: then edge pixels are never blends (a blend of ids 1 and 3 would read
// as 2, a real but wrong geom) and both images equal those of a renderer without MSAA, bit for
// bit. (Measured on MuJoCo 2.2.2: its segmentation colours happen to survive a 4x resolve
// unblended, but depth resolved from a 4x buffer is not the unsampled depth: ~29k pixels of this
// image differ, by ~1 ulp in the flat-colour pass and by up to 0.02 in window depth at
// silhouettes in a lit pass. The exact depth comparison below catches either.)
TEST(RenderSegmentation, TwoObjectsExactAtEdgesWithMsaa) {
  const Scene s = LoadScene(DownCameraXml(1.0, kTwoObjects));
  RenderOptions msaa;
  msaa.msaa_samples = 4;
  Renderer sampled(s.m(), msaa);
  Renderer plain(s.m());
  const int width = 640, height = 480;
  const RenderedImages a = sampled.Render(s.d(), {0, width, height, true, true, true});
  const RenderedImages b = plain.Render(s.d(), {0, width, height, true, true, true});
  EXPECT_EQ(a.segmentation_unmatched_px, 0);
  EXPECT_EQ(cv::countNonZero(a.segmentation != b.segmentation), 0);
  EXPECT_EQ(cv::countNonZero(a.depth_m != b.depth_m), 0);

  const int box = s.geom("box"), ball = s.geom("ball");
  const RenderIntrinsics K = sampled.intrinsics(0, width, height);
  const Rect box_rect = ProjectTopFace(K, -0.12, 0.0, 0.15, 0.1, 0.95);
  const Eigen::Vector3d ball_C(0.1, 0.05, 0.1 - 1.0);  // Camera frame = world frame - (0 0 1).
  int misclassified = 0, edge_px = 0;
  std::set<int> ids;
  for (int v = 0; v < height; ++v) {
    for (int u = 0; u < width; ++u) {
      const int id = a.segmentation.at<int>(v, u);
      ids.insert(id);
      const double in_ball = SphereInside(K, ball_C, 0.07, u, v);
      const double in_box = box_rect.Inside(u, v);
      // The ball is nearer than the box top (depth 0.83 vs 0.95), so it occludes it.
      int expected = -2;  // -2: in an edge band, either neighbour is fine.
      if (in_ball > kEdgeBandPx) {
        expected = ball;
      } else if (in_ball < -kEdgeBandPx) {
        if (in_box > kEdgeBandPx) expected = box;
        if (in_box < -kEdgeBandPx) expected = -1;
      }
      if (expected == -2) {
        ++edge_px;
        if (id != box && id != ball && id != -1) ++misclassified;
      } else if (id != expected) {
        ++misclassified;
      }
    }
  }
  EXPECT_EQ(misclassified, 0);
  EXPECT_GT(edge_px, 100);  // The band is really exercised.
  EXPECT_EQ(ids, (std::set<int>{-1, box, ball}));

  // The RGB pass itself is multisampled: its edges hold blended colours that neither pure object
  // colour (blue box, green ball, black background) explains.
  int blended = 0;
  for (int v = 0; v < height; ++v) {
    for (int u = 0; u < width; ++u) {
      const cv::Vec3b px = a.rgb.at<cv::Vec3b>(v, u);
      if (px[1] > 20 && px[2] > 20) ++blended;  // Some green and some blue in one pixel.
    }
  }
  EXPECT_GT(blended, 0) << "the MSAA RGB pass shows no blended edge pixels";
}

// More than 255 geoms: ids above 255 need the green byte of MuJoCo's segid + 1 colour.
TEST(RenderSegmentation, DecodesIdsBeyondOneByte) {
  constexpr int kCols = 20, kRows = 15;  // 300 boxes, 4 cm apart.
  constexpr double kPitch = 0.04;
  std::ostringstream bodies;
  for (int r = 0; r < kRows; ++r) {
    for (int c = 0; c < kCols; ++c) {
      bodies << "<geom name=\"b" << r << "_" << c
             << "\" type=\"box\" size=\"0.015 0.015 0.01\" pos=\""
             << (c - 0.5 * (kCols - 1)) * kPitch << " " << (0.5 * (kRows - 1) - r) * kPitch
             << " 0\"/>";
    }
  }
  const Scene s = LoadScene(DownCameraXml(1.0, bodies.str(), 45.0));
  ASSERT_GT(s.m()->ngeom, 256);
  Renderer renderer(s.m());
  const int width = 640, height = 480;
  const RenderedImages images = renderer.Render(s.d(), {0, width, height, false, false, true});
  EXPECT_EQ(images.segmentation_unmatched_px, 0);
  const RenderIntrinsics K = renderer.intrinsics(0, width, height);
  int wrong = 0;
  for (int r = 0; r < kRows; ++r) {
    for (int c = 0; c < kCols; ++c) {
      const std::string name = "b" + std::to_string(r) + "_" + std::to_string(c);
      const double x = (c - 0.5 * (kCols - 1)) * kPitch, y = (0.5 * (kRows - 1) - r) * kPitch;
      const int u = static_cast<int>(std::lround(K.cx + K.fx * x / 0.99));
      const int v = static_cast<int>(std::lround(K.cy - K.fy * y / 0.99));
      if (images.segmentation.at<int>(v, u) != s.geom(name.c_str())) ++wrong;
    }
  }
  EXPECT_EQ(wrong, 0);
}

// The centroid of a sphere's rendered silhouette matches the centroid of its analytic pinhole
// mask, which pins cx = (W-1)/2, cy = (H-1)/2, fy and the top-row-first order to ~0.1 px.
TEST(RenderSegmentation, SphereCentroidMatchesPinholeProjection) {
  for (const Eigen::Vector3d& c_W :
       {Eigen::Vector3d(0.0, 0.0, 0.0), Eigen::Vector3d(0.18, 0.09, -0.2)}) {
    std::ostringstream body;
    body << "<geom name=\"ball\" type=\"sphere\" size=\"0.05\" pos=\"" << c_W.transpose() << "\"/>";
    const std::string fine_spheres = "<quality numslices=\"64\" numstacks=\"64\"/>";
    const Scene s = LoadScene(DownCameraXml(1.0, body.str(), 60.0, fine_spheres));
    Renderer renderer(s.m());
    const int width = 400, height = 300;
    const RenderedImages images = renderer.Render(s.d(), {0, width, height, false, false, true});
    const RenderIntrinsics K = renderer.intrinsics(0, width, height);
    const Eigen::Vector3d c_C = c_W - Eigen::Vector3d(0.0, 0.0, 1.0);
    const int ball = s.geom("ball");
    double su = 0, sv = 0, au = 0, av = 0;
    int n = 0, na = 0;
    for (int v = 0; v < height; ++v) {
      for (int u = 0; u < width; ++u) {
        if (images.segmentation.at<int>(v, u) == ball) {
          su += u;
          sv += v;
          ++n;
        }
        if (SphereInside(K, c_C, 0.05, u, v) > 0.0) {
          au += u;
          av += v;
          ++na;
        }
      }
    }
    ASSERT_GT(n, 100);
    ASSERT_GT(na, 100);
    const double du = su / n - au / na, dv = sv / n - av / na;
    EXPECT_LT(std::abs(du), kCentroidTolerancePx) << "centre " << c_W.transpose();
    EXPECT_LT(std::abs(dv), kCentroidTolerancePx) << "centre " << c_W.transpose();
    // The centre's projection itself, for the record (the silhouette centroid of an off-axis
    // sphere lies slightly outward of it).
    std::printf(
        "sphere at (%.2f %.2f %.2f): centroid (%.4f, %.4f) px, analytic (%.4f, %.4f), "
        "centre projects to (%.3f, %.3f)\n",
        c_W.x(), c_W.y(), c_W.z(), su / n, sv / n, au / na, av / na,
        K.cx + K.fx * c_C.x() / -c_C.z(), K.cy - K.fy * c_C.y() / -c_C.z());
  }
}

TEST(RenderRgb, RedBoxIsRedInRgbOrder) {
  // No specular highlight: MuJoCo's default specular 0.5 whitens the face straight under the
  // headlight (measured (255, 101, 101)), which would blur what this test pins (channel order).
  const Scene s = LoadScene(
      "<mujoco><asset><material name=\"red\" rgba=\"1 0 0 1\" specular=\"0\"/></asset>"
      "<worldbody><light pos=\"0 0 3\" dir=\"0 0 -1\"/><camera pos=\"0 0 1\"/>"
      "<geom name=\"box\" type=\"box\" size=\"0.2 0.2 0.05\" material=\"red\"/>"
      "</worldbody></mujoco>");
  for (const int samples : {0, 4}) {
    RenderOptions options;
    options.msaa_samples = samples;
    Renderer renderer(s.m(), options);
    const RenderedImages images = renderer.Render(s.d(), {0, 200, 160, true, false, false});
    ASSERT_EQ(images.rgb.type(), CV_8UC3);
    EXPECT_TRUE(images.depth_m.empty());
    EXPECT_TRUE(images.segmentation.empty());
    const cv::Vec3b centre = images.rgb.at<cv::Vec3b>(80, 100);
    EXPECT_GT(centre[0], 100) << "samples " << samples;
    EXPECT_LT(centre[1], centre[0] / 4) << "samples " << samples;
    EXPECT_LT(centre[2], centre[0] / 4) << "samples " << samples;
    std::printf("red box centre pixel, %d samples: rgb = (%d, %d, %d)\n", samples, centre[0],
                centre[1], centre[2]);
  }
}

TEST(RenderRgb, ImageIsTopRowFirst) {
  // A red box in the upper half of the image (world +y = camera +y = image up) and a blue one in
  // the lower half.
  const Scene s = LoadScene(DownCameraXml(
      1.0,
      "<light pos=\"0 0 3\" dir=\"0 0 -1\"/>"
      "<geom name=\"up\" type=\"box\" size=\"0.1 0.05 0.05\" pos=\"0 0.15 0\" rgba=\"1 0 0 1\"/>"
      "<geom name=\"down\" type=\"box\" size=\"0.1 0.05 0.05\" pos=\"0 -0.15 0\" "
      "rgba=\"0 0 1 1\"/>"));
  Renderer renderer(s.m());
  const int width = 200, height = 200;
  const RenderedImages images = renderer.Render(s.d(), {0, width, height, true, false, true});
  const RenderIntrinsics K = renderer.intrinsics(0, width, height);
  const int v_up = static_cast<int>(std::lround(K.cy - K.fy * 0.15 / 0.95));
  const int v_down = static_cast<int>(std::lround(K.cy + K.fy * 0.15 / 0.95));
  const int u = width / 2;
  EXPECT_EQ(images.segmentation.at<int>(v_up, u), s.geom("up"));
  EXPECT_EQ(images.segmentation.at<int>(v_down, u), s.geom("down"));
  EXPECT_GT(images.rgb.at<cv::Vec3b>(v_up, u)[0], 100);
  EXPECT_GT(images.rgb.at<cv::Vec3b>(v_down, u)[2], 100);
}

TEST(RenderRequest, LargerThanOffscreenBufferIsAClearError) {
  const Scene s = LoadScene(DownCameraXml(1.0, "<geom type=\"sphere\" size=\"0.1\"/>"));
  Renderer renderer(s.m());  // The model keeps MuJoCo's default 640x480 offscreen buffer.
  EXPECT_EQ(renderer.max_width(), 640);
  EXPECT_EQ(renderer.max_height(), 480);
  try {
    (void)renderer.Render(s.d(), {0, 1280, 720, true, true, true});
    ADD_FAILURE() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("1280x720"), std::string::npos) << what;
    EXPECT_NE(what.find("640x480 offscreen buffer"), std::string::npos) << what;
    EXPECT_NE(what.find("offwidth"), std::string::npos) << what;
  }
  EXPECT_THROW((void)renderer.Render(s.d(), {0, 640, 481, true, true, true}),
               std::invalid_argument);
  EXPECT_THROW((void)renderer.Render(s.d(), {1, 64, 48, true, true, true}), std::invalid_argument);
  EXPECT_THROW((void)renderer.fovy_rad(-1), std::invalid_argument);
  // The largest request that fits works, and RenderOptions can enlarge the buffer.
  EXPECT_NO_THROW((void)renderer.Render(s.d(), {0, 640, 480, true, true, true}));
  RenderOptions big;
  big.offscreen_width = 1280;
  big.offscreen_height = 720;
  Renderer large(s.m(), big);
  const RenderedImages images = large.Render(s.d(), {0, 1280, 720, true, true, true});
  EXPECT_EQ(images.rgb.cols, 1280);
  EXPECT_EQ(images.segmentation.rows, 720);
}

TEST(RenderRequest, OffscreenBufferBeyondTheBoundIsAClearError) {
  // Refused by the options (kMaxOffscreenPx = 8192, within what llvmpipe allocates) before any
  // GL call; the renderer's own GL_MAX_RENDERBUFFER_SIZE check stays behind it for drivers with
  // a smaller limit.
  const Scene s = LoadScene(DownCameraXml(1.0, "<geom type=\"sphere\" size=\"0.1\"/>"));
  RenderOptions huge;
  huge.offscreen_width = 1 << 20;
  huge.offscreen_height = 64;
  try {
    Renderer renderer(s.m(), huge);
    ADD_FAILURE() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("offscreen_width = 1048576"), std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("8192"), std::string::npos) << e.what();
  }
}

TEST(Renderer, FovyAndIntrinsicsFollowTheModel) {
  const Scene s = LoadScene(DownCameraXml(1.0, "<geom type=\"sphere\" size=\"0.1\"/>", 58.0));
  Renderer renderer(s.m());
  EXPECT_NEAR(renderer.fovy_rad(0), 58.0 * kPi / 180.0, 1e-12);
  const RenderIntrinsics K = renderer.intrinsics(0, 848, 480);
  EXPECT_NEAR(K.fy, 240.0 / std::tan(29.0 * kPi / 180.0), 1e-9);
  EXPECT_EQ(K.fx, K.fy);
  EXPECT_EQ(K.cx, 423.5);
  EXPECT_EQ(K.cy, 239.5);
  EXPECT_NEAR(renderer.znear(), 0.02, 1e-7);
  EXPECT_NEAR(renderer.zfar(), 50.0, 1e-5);
}

// Several renderers (different models, own and shared contexts) in one process and thread.
TEST(Renderer, SeveralRenderersInterleave) {
  const Scene near_scene = LoadScene(DownCameraXml(0.4, "<geom type=\"plane\" size=\"9 9 1\"/>"));
  const Scene far_scene = LoadScene(DownCameraXml(1.0, "<geom type=\"plane\" size=\"9 9 1\"/>"));
  std::string error;
  std::shared_ptr<GlContext> shared(GlContext::Create(&error));
  ASSERT_NE(shared, nullptr) << error;
  Renderer a(near_scene.m());
  Renderer b(far_scene.m());
  Renderer c(near_scene.m(), shared);
  Renderer d(far_scene.m(), shared);
  const RenderRequest request{0, 64, 48, true, true, true};
  for (int round = 0; round < 3; ++round) {
    EXPECT_NEAR(a.Render(near_scene.d(), request).depth_m.at<float>(24, 32), 0.4, kDepthTolerance);
    EXPECT_NEAR(b.Render(far_scene.d(), request).depth_m.at<float>(24, 32), 1.0, kDepthTolerance);
    EXPECT_NEAR(c.Render(near_scene.d(), request).depth_m.at<float>(24, 32), 0.4, kDepthTolerance);
    EXPECT_NEAR(d.Render(far_scene.d(), request).depth_m.at<float>(24, 32), 1.0, kDepthTolerance);
  }
}

TEST(Renderer, RenderIntoReusesTheImages) {
  const Scene s = LoadScene(DownCameraXml(1.0, kTwoObjects));
  Renderer renderer(s.m());
  RenderedImages out;
  const RenderRequest all{0, 320, 240, true, true, true};
  renderer.Render(s.d(), all, &out);
  const uchar* rgb = out.rgb.data;
  const uchar* depth = out.depth_m.data;
  const uchar* seg = out.segmentation.data;
  renderer.Render(s.d(), all, &out);
  EXPECT_EQ(out.rgb.data, rgb);
  EXPECT_EQ(out.depth_m.data, depth);
  EXPECT_EQ(out.segmentation.data, seg);
  // Images that are not requested are released.
  renderer.Render(s.d(), {0, 320, 240, true, false, false}, &out);
  EXPECT_TRUE(out.depth_m.empty());
  EXPECT_TRUE(out.segmentation.empty());
  EXPECT_FALSE(out.rgb.empty());
}

// ---------------------------------------------------------------------------------------------
// Timings (printed, not asserted): a tabletop-like scene with a textured floor, a skybox, a
// shadow-casting light and ~20 geoms.

std::string TimingSceneXml() {
  std::ostringstream os;
  os << "<mujoco><statistic extent=\"2\" center=\"0 0 0.5\"/>"
     << "<visual><global offwidth=\"1280\" offheight=\"720\"/></visual>"
     << "<asset><texture name=\"sky\" type=\"skybox\" builtin=\"gradient\" rgb1=\"0.3 0.5 0.7\" "
        "rgb2=\"0 0 0\" width=\"256\" height=\"256\"/>"
     << "<texture name=\"grid\" type=\"2d\" builtin=\"checker\" rgb1=\".2 .3 .4\" "
        "rgb2=\".1 .2 .3\" width=\"256\" height=\"256\"/>"
     << "<material name=\"grid\" texture=\"grid\" texrepeat=\"4 4\" reflectance=\"0.2\"/>"
     << "</asset><worldbody>"
     << "<light pos=\"0 0 3\" dir=\"0 0 -1\" castshadow=\"true\"/>"
     << "<camera name=\"global\" pos=\"0 -1.2 1.4\" xyaxes=\"1 0 0 0 0.7 0.7\" fovy=\"58\"/>"
     << "<geom name=\"floor\" type=\"plane\" size=\"3 3 0.1\" material=\"grid\"/>"
     << "<geom name=\"table\" type=\"box\" size=\"0.6 0.4 0.02\" pos=\"0 0 0.7\" "
        "rgba=\".6 .5 .4 1\"/>";
  for (int i = 0; i < 18; ++i) {
    const double x = -0.5 + 0.2 * (i % 6), y = -0.25 + 0.25 * (i / 6);
    const char* type = i % 3 == 0 ? "box" : i % 3 == 1 ? "sphere" : "capsule";
    os << "<body pos=\"" << x << " " << y << " 0.78\"><freejoint/><geom type=\"" << type
       << "\" size=\"0.04 0.03 0.03\" rgba=\"" << (i % 2) << " " << ((i / 2) % 2) << " 0.5 1\"/>"
       << "</body>";
  }
  os << "</worldbody></mujoco>";
  return os.str();
}

// Per-frame cost (ms): the median wall time of a few frames, and the process CPU time per frame
// (all llvmpipe threads), which other processes sharing the machine inflate less.
struct FrameCost {
  double wall_ms = 0.0;
  double cpu_ms = 0.0;
};

double CpuMs() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return 1e3 * static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_nsec);
}

FrameCost MeasureFrame(Renderer* renderer, const mjData* data, const RenderRequest& request,
                       RenderedImages* out) {
  constexpr int kWarmup = 1;
  constexpr int kFrames = 7;
  for (int i = 0; i < kWarmup; ++i) renderer->Render(data, request, out);
  std::vector<double> wall;
  const double cpu_start = CpuMs();
  for (int i = 0; i < kFrames; ++i) {
    const auto start = std::chrono::steady_clock::now();
    renderer->Render(data, request, out);
    wall.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
            .count());
  }
  FrameCost cost;
  cost.cpu_ms = (CpuMs() - cpu_start) / kFrames;
  std::nth_element(wall.begin(), wall.begin() + kFrames / 2, wall.end());
  cost.wall_ms = wall[kFrames / 2];
  return cost;
}

// A measurement, not a check (speed targets live in benchmarks): run it with
//   sim_test --gtest_also_run_disabled_tests --gtest_filter=RenderTiming.*
TEST(RenderTiming, DISABLED_PrintsMsPerFrame) {
  const Scene s = LoadScene(TimingSceneXml());
  struct Config {
    const char* name;
    bool shadows;
    int samples;
  };
  const Config configs[] = {
      {"plain", false, 0}, {"shadows", true, 0}, {"msaa4", false, 4}, {"shadows+msaa4", true, 4}};
  std::printf("\nms per frame, median wall / process CPU (%s), camera 'global':\n",
              Renderer(s.m()).context().Description().c_str());
  std::printf("%-14s %-9s %13s %13s %13s %13s\n", "options", "size", "rgb", "depth", "seg", "all");
  auto cell = [](const FrameCost& c) {
    char text[32];
    std::snprintf(text, sizeof(text), "%6.1f/%6.1f", c.wall_ms, c.cpu_ms);
    return std::string(text);
  };
  for (const Config& config : configs) {
    RenderOptions options;
    options.shadows = config.shadows;
    options.reflections = false;
    options.msaa_samples = config.samples;
    Renderer renderer(s.m(), options);
    RenderedImages out;
    for (const auto& [w, h] : {std::pair<int, int>{848, 480}, std::pair<int, int>{1280, 720}}) {
      const FrameCost rgb = MeasureFrame(&renderer, s.d(), {0, w, h, true, false, false}, &out);
      const FrameCost depth = MeasureFrame(&renderer, s.d(), {0, w, h, false, true, false}, &out);
      const FrameCost seg = MeasureFrame(&renderer, s.d(), {0, w, h, false, false, true}, &out);
      const FrameCost all = MeasureFrame(&renderer, s.d(), {0, w, h, true, true, true}, &out);
      std::printf("%-14s %4dx%-4d %13s %13s %13s %13s\n", config.name, w, h, cell(rgb).c_str(),
                  cell(depth).c_str(), cell(seg).c_str(), cell(all).c_str());
      // The last request asked for everything at w x h.
      EXPECT_EQ(out.rgb.size(), cv::Size(w, h));
      EXPECT_EQ(out.depth_m.size(), cv::Size(w, h));
      EXPECT_EQ(out.segmentation.size(), cv::Size(w, h));
      EXPECT_EQ(out.segmentation_unmatched_px, 0);
    }
  }
}

}  // namespace
}  // namespace odil::sim
