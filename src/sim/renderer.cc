#include "odil/sim/renderer.h"

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "odil/geometry/check.h"

namespace odil::sim {
namespace {

// The few raw OpenGL symbols used outside MuJoCo, fetched through the context's loader so the
// same code works for EGL (GLVND) and OSMesa.
constexpr unsigned int kGlMaxRenderbufferSize = 0x84E8;  // GL_MAX_RENDERBUFFER_SIZE
constexpr unsigned int kGlMaxSamples = 0x8D57;           // GL_MAX_SAMPLES
using GlGetIntegervFn = void (*)(unsigned int, int*);

constexpr int kMaxMsaaSamples = 16;
constexpr double kPi = 3.14159265358979323846;

std::shared_ptr<GlContext> MakeContext() {
  std::string error;
  std::unique_ptr<GlContext> context = GlContext::Create(&error);
  if (context == nullptr) throw std::runtime_error("odil::sim::Renderer: " + error);
  return std::shared_ptr<GlContext>(std::move(context));
}

// MuJoCo's mjr_makeContext reads the offscreen size and sample count from the model. A bitwise
// copy of the mjModel header (its arrays stay shared, nothing is freed through it) lets each
// context get its own values without touching the caller's const model.
mjModel WithOffscreen(const mjModel* model, int width, int height, int samples) {
  mjModel copy = *model;
  copy.vis.global.offwidth = width;
  copy.vis.global.offheight = height;
  copy.vis.quality.offsamples = samples;
  return copy;
}

}  // namespace

void RenderOptions::Validate() const {
  auto fail = [](const std::string& field, const std::string& expected, int value) {
    std::ostringstream os;
    os << "RenderOptions." << field << " = " << value << ": expected " << expected;
    throw std::invalid_argument(os.str());
  };
  if (msaa_samples < 0 || msaa_samples > kMaxMsaaSamples) {
    fail("msaa_samples", "0 (off) .. " + std::to_string(kMaxMsaaSamples), msaa_samples);
  }
  // Upper bounds: what a GPU-less OpenGL renders and allocates in reasonable time and memory
  // (2e9 geoms made MuJoCo's allocator fail with its "Press Enter" handler, issue 23).
  if (offscreen_width < 0 || offscreen_width > kMaxOffscreenPx) {
    fail("offscreen_width", "0 (model's offwidth) .. " + std::to_string(kMaxOffscreenPx),
         offscreen_width);
  }
  if (offscreen_height < 0 || offscreen_height > kMaxOffscreenPx) {
    fail("offscreen_height", "0 (model's offheight) .. " + std::to_string(kMaxOffscreenPx),
         offscreen_height);
  }
  if (max_scene_geoms < 1 || max_scene_geoms > kMaxSceneGeoms) {
    fail("max_scene_geoms", "1 .. " + std::to_string(kMaxSceneGeoms), max_scene_geoms);
  }
}

struct Renderer::Impl {
  const mjModel* model = nullptr;
  RenderOptions options;
  std::shared_ptr<GlContext> context;

  mjvScene scene;
  mjvOption vis_options;
  mjvPerturb perturb;
  mjvCamera camera;
  // Unsampled context: depth and segmentation (and RGB too when msaa_samples == 0).
  mjrContext exact;
  // Multisampled context for the RGB pass; only made when msaa_samples > 0.
  mjrContext multisampled;
  bool has_scene = false;
  bool has_exact = false;
  bool has_multisampled = false;
  int width = 0;
  int height = 0;

  // Bottom-up staging buffers for mjr_readPixels, sized for the whole offscreen buffer once.
  std::vector<unsigned char> rgb_rows;
  std::vector<float> depth_rows;
  // segid -> model geom id (-1: not a geom), rebuilt per frame, grown only when needed.
  std::vector<int> segid_to_geom;

  Impl(const mjModel* m, std::shared_ptr<GlContext> ctx, RenderOptions opts)
      : model(m), options(opts), context(std::move(ctx)) {
    if (model == nullptr) throw std::invalid_argument("odil::sim::Renderer: model is null");
    if (context == nullptr) throw std::invalid_argument("odil::sim::Renderer: context is null");
    options.Validate();
    width = options.offscreen_width > 0 ? options.offscreen_width : model->vis.global.offwidth;
    height = options.offscreen_height > 0 ? options.offscreen_height : model->vis.global.offheight;
    context->MakeCurrent();
    CheckLimits();

    mjv_defaultScene(&scene);
    mjr_defaultContext(&exact);
    mjr_defaultContext(&multisampled);
    try {
      MakeResources();
    } catch (...) {
      FreeResources();
      throw;
    }
  }

  ~Impl() {
    context->MakeCurrent();
    FreeResources();
  }

  void MakeResources() {
    mjv_makeScene(model, &scene, options.max_scene_geoms);
    has_scene = true;
    mjv_defaultOption(&vis_options);
    // A simulated camera sees geoms only: no sites (the default shows groups 0-2), no tendons.
    for (int g = 0; g < mjNGROUP; ++g) vis_options.sitegroup[g] = 0;
    vis_options.flags[mjVIS_TENDON] = 0;
    mjv_defaultPerturb(&perturb);
    mjv_defaultCamera(&camera);
    camera.type = mjCAMERA_FIXED;

    const mjModel exact_model = WithOffscreen(model, width, height, 0);
    mjr_makeContext(&exact_model, &exact, mjFONTSCALE_100);
    has_exact = true;
    CheckMade(exact, 0);
    if (options.msaa_samples > 0) {
      const mjModel sampled_model = WithOffscreen(model, width, height, options.msaa_samples);
      mjr_makeContext(&sampled_model, &multisampled, mjFONTSCALE_100);
      has_multisampled = true;
      CheckMade(multisampled, options.msaa_samples);
    }

    rgb_rows.resize(static_cast<size_t>(3) * width * height);
    depth_rows.resize(static_cast<size_t>(width) * height);
    segid_to_geom.reserve(options.max_scene_geoms);
  }

  void FreeResources() {
    if (has_multisampled) mjr_freeContext(&multisampled);
    if (has_exact) mjr_freeContext(&exact);
    if (has_scene) mjv_freeScene(&scene);
    has_multisampled = has_exact = has_scene = false;
  }

  // mjr_makeContext calls mju_error (which exits the process) when it cannot allocate the
  // framebuffer, so the limits are checked first and reported as an exception.
  void CheckLimits() const {
    auto get_integer = reinterpret_cast<GlGetIntegervFn>(context->GetProcAddress("glGetIntegerv"));
    if (get_integer == nullptr) throw std::runtime_error("odil::sim::Renderer: no glGetIntegerv");
    int max_size = 0;
    int max_samples = 0;
    get_integer(kGlMaxRenderbufferSize, &max_size);
    get_integer(kGlMaxSamples, &max_samples);
    std::ostringstream os;
    os << "odil::sim::Renderer: ";
    if (width < 1 || height < 1) {
      os << "offscreen buffer " << width << "x" << height
         << " is empty (set <visual><global offwidth offheight> or RenderOptions.offscreen_*)";
      throw std::runtime_error(os.str());
    }
    if (width > max_size || height > max_size) {
      os << "offscreen buffer " << width << "x" << height << " exceeds the " << context->backend()
         << " limit GL_MAX_RENDERBUFFER_SIZE = " << max_size;
      throw std::runtime_error(os.str());
    }
    if (options.msaa_samples > max_samples) {
      os << "RenderOptions.msaa_samples = " << options.msaa_samples << " exceeds the "
         << context->backend() << " limit GL_MAX_SAMPLES = " << max_samples;
      throw std::runtime_error(os.str());
    }
  }

  void CheckMade(const mjrContext& con, int samples) const {
    if (con.offFBO == 0 || con.offWidth != width || con.offHeight != height ||
        con.offSamples != samples) {
      std::ostringstream os;
      os << "odil::sim::Renderer: MuJoCo made a " << con.offWidth << "x" << con.offHeight << " ("
         << con.offSamples << " samples) offscreen buffer, asked for " << width << "x" << height
         << " (" << samples << " samples)";
      throw std::runtime_error(os.str());
    }
  }

  void CheckCamera(int camera_id) const {
    if (camera_id < 0 || camera_id >= model->ncam) {
      std::ostringstream os;
      os << "odil::sim::Renderer: camera_id " << camera_id << " is out of range: the model has "
         << model->ncam << " cameras";
      throw std::invalid_argument(os.str());
    }
  }

  void CheckRequest(const RenderRequest& request) const {
    CheckCamera(request.camera_id);
    if (request.width < 1 || request.height < 1 || request.width > width ||
        request.height > height) {
      std::ostringstream os;
      os << "odil::sim::Renderer: requested " << request.width << "x" << request.height
         << " image does not fit the " << width << "x" << height
         << " offscreen buffer (raise <visual><global offwidth=\"..\" offheight=\"..\"/> in the "
            "MJCF or RenderOptions.offscreen_width/height)";
      throw std::invalid_argument(os.str());
    }
  }

  // The exact pass: flat per-geom colours (segid + 1), no lighting, shadows, reflections,
  // skybox, fog or haze, into the unsampled buffer, so every pixel's colour is one geom's id and
  // its depth is that geom's surface.
  void RenderExact(const mjrRect& viewport, const RenderRequest& request, RenderedImages* out) {
    scene.flags[mjRND_SEGMENT] = 1;
    scene.flags[mjRND_IDCOLOR] = 1;
    scene.flags[mjRND_SHADOW] = 0;
    scene.flags[mjRND_REFLECTION] = 0;
    scene.flags[mjRND_SKYBOX] = 0;
    scene.flags[mjRND_FOG] = 0;
    scene.flags[mjRND_HAZE] = 0;
    mjr_setBuffer(mjFB_OFFSCREEN, &exact);
    mjr_render(viewport, &scene, &exact);
    mjr_readPixels(request.segmentation ? rgb_rows.data() : nullptr,
                   request.depth ? depth_rows.data() : nullptr, viewport, &exact);
    const int w = request.width;
    const int h = request.height;

    if (request.depth) {
      // OpenGL's window depth d in [0, 1] of a perspective projection with near n and far f
      // (glFrustum, glDepthRange(0, 1)) is d = f/(f-n) (1 - n/z), so z = n / (1 - d (1 - n/f)).
      // The planes are the ones MuJoCo's projection used (scene camera 0 after the update).
      const double n = scene.camera[0].frustum_near;
      const double f = scene.camera[0].frustum_far;
      const double k = 1.0 - n / f;
      out->depth_m.create(h, w, CV_32FC1);
      for (int row = 0; row < h; ++row) {
        const float* src = depth_rows.data() + static_cast<size_t>(h - 1 - row) * w;
        float* dst = out->depth_m.ptr<float>(row);
        for (int col = 0; col < w; ++col) {
          const double d = src[col];
          dst[col] = d >= 1.0 ? 0.0f : static_cast<float>(n / (1.0 - d * k));
        }
      }
    } else {
      out->depth_m.release();
    }

    out->segmentation_unmatched_px = 0;
    if (request.segmentation) {
      // MuJoCo 2.2 paints geom i of the scene with the 24-bit colour segid + 1 split little-end
      // first: r = id & 0xff, g = (id >> 8) & 0xff, b = (id >> 16) & 0xff; the cleared
      // background is black (id 0). Colours are exact because nothing is lit or blended.
      segid_to_geom.assign(static_cast<size_t>(scene.ngeom), -1);
      for (int i = 0; i < scene.ngeom; ++i) {
        const mjvGeom& geom = scene.geoms[i];
        if (geom.segid < 0) continue;
        if (static_cast<size_t>(geom.segid) >= segid_to_geom.size()) {
          segid_to_geom.resize(static_cast<size_t>(geom.segid) + 1, -1);
        }
        segid_to_geom[geom.segid] = geom.objtype == mjOBJ_GEOM ? geom.objid : -1;
      }
      const int known = static_cast<int>(segid_to_geom.size());
      int unmatched = 0;
      out->segmentation.create(h, w, CV_32SC1);
      for (int row = 0; row < h; ++row) {
        const unsigned char* src = rgb_rows.data() + static_cast<size_t>(h - 1 - row) * 3 * w;
        int* dst = out->segmentation.ptr<int>(row);
        for (int col = 0; col < w; ++col) {
          const unsigned char* px = src + 3 * col;
          const int segid = (px[0] | (px[1] << 8) | (px[2] << 16)) - 1;
          if (segid < 0) {
            dst[col] = -1;
          } else if (segid < known) {
            dst[col] = segid_to_geom[segid];
          } else {
            dst[col] = -1;
            ++unmatched;
          }
        }
      }
      out->segmentation_unmatched_px = unmatched;
    } else {
      out->segmentation.release();
    }
  }

  void RenderRgb(const mjrRect& viewport, const RenderRequest& request, RenderedImages* out) {
    scene.flags[mjRND_SEGMENT] = 0;
    scene.flags[mjRND_IDCOLOR] = 0;
    scene.flags[mjRND_SHADOW] = options.shadows;
    scene.flags[mjRND_REFLECTION] = options.reflections;
    scene.flags[mjRND_SKYBOX] = options.skybox;
    scene.flags[mjRND_FOG] = 0;
    scene.flags[mjRND_HAZE] = 1;  // MuJoCo's default.
    mjrContext* con = has_multisampled ? &multisampled : &exact;
    mjr_setBuffer(mjFB_OFFSCREEN, con);
    mjr_render(viewport, &scene, con);
    // With multisampling mjr_readPixels first resolves (blits) into MuJoCo's resolve buffer.
    mjr_readPixels(rgb_rows.data(), nullptr, viewport, con);
    const int w = request.width;
    const int h = request.height;
    const cv::Mat bottom_up(h, w, CV_8UC3, rgb_rows.data());
    out->rgb.create(h, w, CV_8UC3);
    cv::flip(bottom_up, out->rgb, 0);
  }

  void Render(const mjData* data, const RenderRequest& request, RenderedImages* out) {
    ODIL_CHECK(data != nullptr && out != nullptr, "Renderer::Render: null data or output");
    CheckRequest(request);
    context->MakeCurrent();
    camera.fixedcamid = request.camera_id;
    // mjv_updateScene takes mjData* but only reads the state (it uses d's arena for scratch
    // space), so the caller's const data is passed through.
    mjv_updateScene(model, const_cast<mjData*>(data), &vis_options, &perturb, &camera,
                    mjCAT_STATIC | mjCAT_DYNAMIC, &scene);
    const mjrRect viewport = {0, 0, request.width, request.height};
    if (request.depth || request.segmentation) {
      RenderExact(viewport, request, out);
    } else {
      out->depth_m.release();
      out->segmentation.release();
      out->segmentation_unmatched_px = 0;
    }
    if (request.rgb) {
      RenderRgb(viewport, request, out);
    } else {
      out->rgb.release();
    }
  }
};

Renderer::Renderer(const mjModel* model, RenderOptions options)
    : Renderer(model, MakeContext(), options) {}

Renderer::Renderer(const mjModel* model, std::shared_ptr<GlContext> context, RenderOptions options)
    : impl_(std::make_unique<Impl>(model, std::move(context), options)) {}

Renderer::~Renderer() = default;

RenderedImages Renderer::Render(const mjData* data, const RenderRequest& request) {
  RenderedImages out;
  impl_->Render(data, request, &out);
  return out;
}

void Renderer::Render(const mjData* data, const RenderRequest& request, RenderedImages* out) {
  impl_->Render(data, request, out);
}

double Renderer::fovy_rad(int camera_id) const {
  impl_->CheckCamera(camera_id);
  return impl_->model->cam_fovy[camera_id] * kPi / 180.0;
}

RenderIntrinsics Renderer::intrinsics(int camera_id, int width, int height) const {
  const double fy = 0.5 * height / std::tan(0.5 * fovy_rad(camera_id));
  return RenderIntrinsics{fy, fy, 0.5 * (width - 1), 0.5 * (height - 1)};
}

int Renderer::max_width() const { return impl_->width; }
int Renderer::max_height() const { return impl_->height; }

double Renderer::znear() const {
  return static_cast<double>(impl_->model->vis.map.znear) * impl_->model->stat.extent;
}
double Renderer::zfar() const {
  return static_cast<double>(impl_->model->vis.map.zfar) * impl_->model->stat.extent;
}

const RenderOptions& Renderer::options() const { return impl_->options; }
const GlContext& Renderer::context() const { return *impl_->context; }

}  // namespace odil::sim
