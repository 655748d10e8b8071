#pragma once
// Offscreen CPU rendering of a MuJoCo 2.2 scene from a model camera: RGB, metric depth and
// per-geom segmentation (docs/rendering.md).
//
// Camera convention: a MuJoCo camera looks along its -z axis with +y up and +x to the right of
// the image. Depth is the positive distance along the optical axis (the camera's -z), in metres,
// not the distance along the pixel's ray. The images follow the pinhole model
//   fy = (H/2) / tan(fovy/2),  fx = fy (square pixels),  cx = (W-1)/2,  cy = (H-1)/2
// with pixel (u, v) = (column, row), row 0 at the top and pixel centres at integer coordinates.
//
// Only geoms are drawn (no sites, tendons, frames or labels), with MuJoCo's default geom groups
// 0, 1 and 2 visible; geoms in groups 3-5 (conventionally collision-only) are not rendered.

#include <mujoco/mujoco.h>

#include <memory>
#include <opencv2/core.hpp>

#include "odil/sim/gl_context.h"

namespace odil::sim {

/// Bounds of RenderOptions (RenderOptions::Validate).
constexpr int kMaxOffscreenPx = 8192;
constexpr int kMaxSceneGeoms = 100000;

struct RenderOptions {
  // Shadow maps in the RGB pass. Off by default: at 848x480 on llvmpipe the RGB pass costs about
  // 3x more with shadows (docs/rendering.md), and the 10 Hz loop renders several cameras.
  bool shadows = false;
  // Mirror reflections of planes with reflectance > 0 in the RGB pass.
  bool reflections = false;
  // The model's skybox texture (if it has one) as the RGB background.
  bool skybox = true;
  // Multisamples for the RGB pass only (0 = off; MuJoCo's own default is 4). Depth and
  // segmentation always come from a second, unsampled framebuffer, so they stay exact whatever
  // this is. Off by default because 4x costs about 3x per RGB pass on llvmpipe (which allows at
  // most 4).
  int msaa_samples = 0;
  // Size of the offscreen framebuffers (px); 0 takes the model's <visual><global offwidth/
  // offheight> (MuJoCo's default 640x480). A request larger than this is rejected.
  int offscreen_width = 0;
  int offscreen_height = 0;
  // Capacity of the abstract scene: geoms beyond it are silently not drawn by MuJoCo.
  int max_scene_geoms = 2000;

  /// Throws std::invalid_argument naming the field if a value is out of range.
  void Validate() const;
};

struct RenderedImages {
  cv::Mat rgb;           // CV_8UC3, RGB order, top row first (empty if not requested)
  cv::Mat depth_m;       // CV_32FC1, metres along the camera's optical axis; 0 where nothing was
                         // hit (at/after zfar); empty if not requested
  cv::Mat segmentation;  // CV_32SC1, model geom id per pixel, -1 = no geom (empty if not
                         // requested)
  // Segmentation pixels whose colour matched no geom of the scene (they are set to -1). Always 0
  // unless the segmentation pass was blended; a test hook more than a run-time signal.
  int segmentation_unmatched_px = 0;
};

struct RenderRequest {
  int camera_id = 0;  // model camera id (mj_name2id(m, mjOBJ_CAMERA, name))
  int width = 640;    // px
  int height = 480;   // px
  bool rgb = true;
  bool depth = true;
  bool segmentation = true;
};

/// Pinhole intrinsics (px) of a rendered image; see the convention at the top of this file.
struct RenderIntrinsics {
  double fx = 0.0;
  double fy = 0.0;
  double cx = 0.0;
  double cy = 0.0;
};

class Renderer {
 public:
  /// Makes its own GL context (GlContext::Create). The model must outlive the renderer. Throws
  /// std::invalid_argument for bad options and std::runtime_error with a clear message if no GL
  /// context can be made or the offscreen buffer exceeds what the GL implementation allows.
  explicit Renderer(const mjModel* model, RenderOptions options = {});
  /// Shares `context` (which must not be null) with other renderers, e.g. one per model.
  Renderer(const mjModel* model, std::shared_ptr<GlContext> context, RenderOptions options = {});
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;
  ~Renderer();

  /// Renders what `request` asks for from the model camera request.camera_id. `data` must have
  /// been mj_forward'ed (camera and geom poses are read from it, not recomputed). Makes the
  /// renderer's GL context current on the calling thread. Throws std::invalid_argument if the
  /// camera id is out of range or the size is not positive or exceeds max_width() x
  /// max_height().
  RenderedImages Render(const mjData* data, const RenderRequest& request);
  /// As above, writing into *out and reusing its images when their sizes match (no allocation
  /// per frame in a control loop). Images that were not requested are released.
  void Render(const mjData* data, const RenderRequest& request, RenderedImages* out);

  /// Vertical field of view of model camera `camera_id` (rad). Throws std::invalid_argument if
  /// the id is out of range.
  double fovy_rad(int camera_id) const;
  /// Intrinsics of a width x height image from camera `camera_id` (same throws as fovy_rad).
  RenderIntrinsics intrinsics(int camera_id, int width, int height) const;

  /// Largest image that Render accepts (the offscreen buffer size, px).
  int max_width() const;
  int max_height() const;
  /// Clipping planes (m): znear = vis.map.znear * stat.extent, zfar = vis.map.zfar * stat.extent.
  /// Geometry nearer than znear is clipped; depth is 0 at and beyond zfar.
  double znear() const;
  double zfar() const;

  const RenderOptions& options() const;
  const GlContext& context() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace odil::sim
