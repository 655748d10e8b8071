#include "odil/playback/recording.h"

#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <set>

#include "odil/camera/image_io.h"
#include "odil/config/user_path.h"
#include "odil/config/yaml_node.h"
#include "odil/geometry/check.h"

namespace odil::playback {
namespace fs = std::filesystem;
using config::ConfigError;
using config::ShownText;
using nlohmann::json;

namespace {

constexpr const char* kFormat = "odil.recording";
constexpr const char* kManifest = "recording.json";

// --- Writing ---------------------------------------------------------------------------------

json ToJson(const Eigen::VectorXd& v) {
  json a = json::array();
  for (int i = 0; i < v.size(); ++i) a.push_back(v[i]);
  return a;
}

json PoseToJson(const geometry::Pose& X) {
  const Eigen::Quaterniond& q = X.rotation();
  return {{"xyz", ToJson(X.translation())},
          {"quat_xyzw", ToJson(Eigen::Vector4d(q.x(), q.y(), q.z(), q.w()))}};
}

json IntrinsicsToJson(const camera::Intrinsics& k) {
  return {{"width", k.width}, {"height", k.height}, {"fx", k.fx},
          {"fy", k.fy},       {"cx", k.cx},         {"cy", k.cy}};
}

json JointStateToJson(const robot::JointState& s) {
  json j;
  j["stamp_s"] = s.stamp_s;
  for (robot::Arm arm : {robot::Arm::kLeft, robot::Arm::kRight}) {
    const int a = robot::Index(arm);
    json& side = j[robot::ToString(arm)];
    side["q_rad"] = ToJson(s.position_rad[a]);
    side["qd_rad_s"] = ToJson(s.velocity_rad_s[a]);
    side["gripper_opening_m"] = s.gripper_opening_m[a];
  }
  return j;
}

json PeriodToJson(const Period& p) {
  json j = json::object();
  if (p.has_joint_state) j["joint_state"] = JointStateToJson(p.joint_state);
  json commands = json::array();
  for (const JointCommand& c : p.joint_commands) {
    commands.push_back({{"arm", robot::ToString(c.arm)}, {"q_target_rad", ToJson(c.q_target_rad)}});
  }
  j["joint_commands"] = commands;
  json grippers = json::array();
  for (const GripperCommand& c : p.gripper_commands) {
    grippers.push_back({{"arm", robot::ToString(c.arm)},
                        {"opening_m", c.opening_m},
                        {"max_force_n", c.max_force_n}});
  }
  j["gripper_commands"] = grippers;
  json frames = json::array();
  for (const FrameRef& f : p.frames) {
    frames.push_back({{"camera", f.camera},
                      {"rgb", f.rgb_file},
                      {"depth", f.depth_file},
                      {"stamp_s", f.stamp_s}});
  }
  j["frames"] = frames;
  if (p.stop) j["stop"] = true;
  return j;
}

const char* MountName(robot::CameraMount mount) {
  return mount == robot::CameraMount::kEyeToHand ? "eye_to_hand" : "eye_in_hand";
}

/// Camera names become file names: anything but letters, digits, '-' and '_' becomes '_'.
std::string FileStem(const std::string& name) {
  std::string stem = name.empty() ? "camera" : name;
  for (char& c : stem) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '-' || c == '_';
    if (!ok) c = '_';
  }
  return stem;
}

// --- Reading ---------------------------------------------------------------------------------

/// Errors name the manifest and the JSON path of the field ("periods[3].frames[0].rgb").
class Reader {
 public:
  explicit Reader(std::string file) : file_(std::move(file)) {}
  [[noreturn]] void Fail(const std::string& where, const std::string& what) const {
    throw ConfigError(file_ + ": " + where + ": " + what);
  }
  const json& Field(const json& parent, const std::string& where, const char* key) const {
    if (!parent.is_object()) Fail(where, "expected an object");
    const auto it = parent.find(key);
    if (it == parent.end()) Fail(Join(where, key), "missing required field");
    return *it;
  }
  double Number(const json& parent, const std::string& where, const char* key) const {
    const json& v = Field(parent, where, key);
    if (!v.is_number()) Fail(Join(where, key), "expected a number");
    const double x = v.get<double>();
    if (!std::isfinite(x)) Fail(Join(where, key), "expected a finite number");
    return x;
  }
  int Integer(const json& parent, const std::string& where, const char* key) const {
    const json& v = Field(parent, where, key);
    if (!v.is_number_integer()) Fail(Join(where, key), "expected an integer");
    // JSON integers above 2^63 - 1 are stored unsigned; get<std::int64_t>() would wrap them
    // (18446744073709551615 read as -1).
    constexpr std::int64_t kLimit = 1000000000;
    const bool in_range = v.is_number_unsigned()
                              ? v.get<std::uint64_t>() <= static_cast<std::uint64_t>(kLimit)
                              : v.get<std::int64_t>() >= -kLimit && v.get<std::int64_t>() <= kLimit;
    if (!in_range) Fail(Join(where, key), "integer out of range (|n| <= 10^9)");
    return static_cast<int>(v.get<std::int64_t>());
  }
  std::string String(const json& parent, const std::string& where, const char* key) const {
    const json& v = Field(parent, where, key);
    if (!v.is_string()) Fail(Join(where, key), "expected a string");
    return v.get<std::string>();
  }
  const json& Array(const json& parent, const std::string& where, const char* key,
                    std::size_t max_size) const {
    const json& v = Field(parent, where, key);
    if (!v.is_array()) Fail(Join(where, key), "expected a list");
    if (v.size() > max_size) {
      Fail(Join(where, key), std::to_string(v.size()) + " entries, more than the " +
                                 std::to_string(max_size) + " a recording may have");
    }
    return v;
  }
  template <int N>
  Eigen::Matrix<double, N, 1> Vector(const json& parent, const std::string& where,
                                     const char* key) const {
    const json& v = Array(parent, where, key, std::numeric_limits<std::size_t>::max());
    if (v.size() != static_cast<std::size_t>(N)) {
      Fail(Join(where, key),
           "expected " + std::to_string(N) + " numbers, got " + std::to_string(v.size()));
    }
    Eigen::Matrix<double, N, 1> out;
    for (int i = 0; i < N; ++i) {
      if (!v[i].is_number() || !std::isfinite(v[i].get<double>())) {
        Fail(Join(where, key) + "[" + std::to_string(i) + "]", "expected a finite number");
      }
      out[i] = v[i].get<double>();
    }
    return out;
  }
  robot::Arm Arm(const json& parent, const std::string& where, const char* key) const {
    const std::string name = String(parent, where, key);
    if (name == "left") return robot::Arm::kLeft;
    if (name == "right") return robot::Arm::kRight;
    Fail(Join(where, key), "expected left or right, got '" + ShownText(name) + "'");
  }
  static std::string Join(const std::string& where, const std::string& key) {
    return where.empty() ? key : where + "." + key;
  }
  static std::string Item(const std::string& where, std::size_t i) {
    return where + "[" + std::to_string(i) + "]";
  }

 private:
  std::string file_;
};

geometry::Pose ReadPose(const Reader& r, const json& parent, const std::string& where,
                        const char* key) {
  const json& node = r.Field(parent, where, key);
  const std::string at = Reader::Join(where, key);
  const Eigen::Vector3d xyz = r.Vector<3>(node, at, "xyz");
  const Eigen::Vector4d q = r.Vector<4>(node, at, "quat_xyzw");
  if (!(std::abs(q.norm() - 1.0) <= 1e-9)) r.Fail(at + ".quat_xyzw", "not a unit quaternion");
  // The constructor renormalises, which can move the quaternion's last bit (~1e-16).
  return geometry::Pose(Eigen::Quaterniond(q[3], q[0], q[1], q[2]), xyz);
}

camera::Intrinsics ReadIntrinsics(const Reader& r, const json& parent, const std::string& where) {
  const json& node = r.Field(parent, where, "intrinsics");
  const std::string at = Reader::Join(where, "intrinsics");
  camera::Intrinsics k;
  k.width = r.Integer(node, at, "width");
  k.height = r.Integer(node, at, "height");
  k.fx = r.Number(node, at, "fx");
  k.fy = r.Number(node, at, "fy");
  k.cx = r.Number(node, at, "cx");
  k.cy = r.Number(node, at, "cy");
  try {
    k.Validate();
  } catch (const std::invalid_argument& e) {
    r.Fail(at, e.what());
  }
  // After Validate (width, height > 0), so the product cannot be negative; int64 cannot overflow.
  if (k.width > kMaxImageSidePx || k.height > kMaxImageSidePx ||
      std::int64_t{k.width} * k.height > kMaxImagePixels) {
    r.Fail(at, std::to_string(k.width) + " x " + std::to_string(k.height) +
                   " px is larger than a recording may have (" + std::to_string(kMaxImageSidePx) +
                   " px per side, " + std::to_string(kMaxImagePixels) + " px in all)");
  }
  return k;
}

robot::JointState ReadJointState(const Reader& r, const json& node, const std::string& where) {
  robot::JointState s;
  s.stamp_s = r.Number(node, where, "stamp_s");
  for (robot::Arm arm : {robot::Arm::kLeft, robot::Arm::kRight}) {
    const int a = robot::Index(arm);
    const char* name = robot::ToString(arm);
    const json& side = r.Field(node, where, name);
    const std::string at = Reader::Join(where, name);
    s.position_rad[a] = r.Vector<robot::kArmDof>(side, at, "q_rad");
    s.velocity_rad_s[a] = r.Vector<robot::kArmDof>(side, at, "qd_rad_s");
    s.gripper_opening_m[a] = r.Number(side, at, "gripper_opening_m");
  }
  return s;
}

/// A file named in the manifest: relative, inside the folder (no '..', no absolute path), and
/// a regular file. Control characters are refused: a NUL would cut the name short in every
/// system call (checking one file and naming another), and a newline garbles messages.
std::string ReadFileName(const Reader& r, const json& parent, const std::string& where,
                         const char* key, const fs::path& dir) {
  const std::string at = Reader::Join(where, key);
  const std::string name = r.String(parent, where, key);
  if (name.size() > kMaxFileNameLength) {
    r.Fail(at, "file name of " + std::to_string(name.size()) + " characters (at most " +
                   std::to_string(kMaxFileNameLength) + ")");
  }
  for (const char c : name) {
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) {
      // Shown escaped: printed as is, a NUL would end the message there.
      std::string shown;
      for (const char d : name) {
        const auto byte = static_cast<unsigned char>(d);
        char escaped[8];
        std::snprintf(escaped, sizeof(escaped), "\\x%02x", byte);
        shown += byte < 0x20 || byte == 0x7f ? std::string(escaped) : std::string(1, d);
      }
      r.Fail(at, "file name '" + ShownText(shown) + "' contains a control character");
    }
  }
  const fs::path p(name);
  bool inside = !name.empty() && p.is_relative();
  for (const fs::path& part : p) inside = inside && part != ".." && part != ".";
  if (!inside) r.Fail(at, "'" + ShownText(name) + "' is not a file inside the folder");
  const std::string problem = config::RegularFileProblem(dir / p);
  if (!problem.empty()) r.Fail(at, "file '" + ShownText((dir / p).string()) + "' " + problem);
  return name;
}

Period ReadPeriod(const Reader& r, const json& node, const std::string& where,
                  const Recording& recording, const fs::path& dir) {
  if (!node.is_object()) r.Fail(where, "expected an object");
  Period p;
  if (node.contains("joint_state")) {
    p.has_joint_state = true;
    p.joint_state = ReadJointState(r, node["joint_state"], where + ".joint_state");
  }
  const json& commands = r.Array(node, where, "joint_commands", kMaxPerPeriod);
  for (std::size_t i = 0; i < commands.size(); ++i) {
    const std::string at = Reader::Item(where + ".joint_commands", i);
    p.joint_commands.push_back(
        {r.Arm(commands[i], at, "arm"), r.Vector<robot::kArmDof>(commands[i], at, "q_target_rad")});
  }
  const json& grippers = r.Array(node, where, "gripper_commands", kMaxPerPeriod);
  for (std::size_t i = 0; i < grippers.size(); ++i) {
    const std::string at = Reader::Item(where + ".gripper_commands", i);
    p.gripper_commands.push_back({r.Arm(grippers[i], at, "arm"),
                                  r.Number(grippers[i], at, "opening_m"),
                                  r.Number(grippers[i], at, "max_force_n")});
  }
  const json& frames = r.Array(node, where, "frames", kMaxPerPeriod);
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const std::string at = Reader::Item(where + ".frames", i);
    FrameRef f;
    f.camera = r.Integer(frames[i], at, "camera");
    if (f.camera < 0 || f.camera >= static_cast<int>(recording.cameras.size())) {
      r.Fail(at + ".camera", "no camera with index " + std::to_string(f.camera) +
                                 " (the manifest has " + std::to_string(recording.cameras.size()) +
                                 ")");
    }
    f.rgb_file = ReadFileName(r, frames[i], at, "rgb", dir);
    f.depth_file = ReadFileName(r, frames[i], at, "depth", dir);
    f.stamp_s = r.Number(frames[i], at, "stamp_s");
    p.frames.push_back(f);
  }
  if (node.contains("stop")) {
    if (!node["stop"].is_boolean()) r.Fail(where + ".stop", "expected true or false");
    p.stop = node["stop"].get<bool>();
  }
  return p;
}

/// The deepest nesting of arrays and objects in a JSON text, counted without parsing (brackets
/// inside strings do not count). Stops counting once above `limit`.
int JsonNesting(const std::string& text, int limit) {
  int depth = 0;
  int deepest = 0;
  bool in_string = false;
  for (std::size_t i = 0; i < text.size() && deepest <= limit; ++i) {
    const char c = text[i];
    if (in_string) {
      if (c == '\\') {
        ++i;  // The escaped character, a quote included, does not end the string.
      } else if (c == '"') {
        in_string = false;
      }
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      deepest = std::max(deepest, ++depth);
    } else if ((c == ']' || c == '}') && depth > 0) {
      --depth;
    }
  }
  return deepest;
}

/// The whole of a file, or a ConfigError naming it (missing, not a regular file, larger than
/// `max_bytes`, unreadable).
std::string ReadWholeFile(const fs::path& path, std::uintmax_t max_bytes) {
  config::RequireRegularFile(path, "file");
  std::error_code ec;
  const std::uintmax_t size = fs::file_size(path, ec);
  if (ec) throw ConfigError(ShownText(path.string()) + ": cannot be read: " + ec.message());
  if (size > max_bytes) {
    throw ConfigError(ShownText(path.string()) + ": " + std::to_string(size) +
                      " bytes, more than the " + std::to_string(max_bytes) +
                      " this file may have in a recording");
  }
  std::ifstream in(path, std::ios::binary);
  std::string bytes(static_cast<std::size_t>(size), '\0');
  in.read(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!in) throw ConfigError(ShownText(path.string()) + ": cannot be read");
  return bytes;
}

// --- Depth TIFF header ---------------------------------------------------------------------------
// OpenCV decodes whatever format it recognises and allocates the size a header declares (up to
// 2^30 pixels, and throws cv::Exception above that), so the depth file's first directory is read
// here and checked against the camera before any pixel is decoded. Classic TIFF (TIFF 6.0): an
// 8-byte header ("II" or "MM", 42, the offset of the first directory), then directories of
// 12-byte entries (tag, type, count, value or offset).

struct TiffBytes {
  const std::string& bytes;
  bool little_endian;
  bool Has(std::uint64_t at, std::uint64_t n) const {
    return at <= bytes.size() && n <= bytes.size() - at;
  }
  std::uint32_t Get(std::size_t at, int n) const {  // Callers check Has(at, n) first.
    std::uint32_t v = 0;
    for (int i = 0; i < n; ++i) {
      const auto byte = static_cast<unsigned char>(bytes[at + static_cast<std::size_t>(i)]);
      v |= std::uint32_t{byte} << (8 * (little_endian ? i : n - 1 - i));
    }
    return v;
  }
};

/// "" if `bytes` is what the recorder writes for a width x height depth image: a classic TIFF
/// whose first directory declares that size, one 32-bit IEEE float sample per pixel, and
/// strips (libtiff sizes tiles from the file); otherwise what is wrong.
std::string DepthTiffProblem(const std::string& bytes, int width, int height) {
  if (bytes.size() < 8 ||
      !(bytes.compare(0, 4, "II*\0", 4) == 0 || bytes.compare(0, 4, "MM\0*", 4) == 0)) {
    return "not a TIFF file (the recorder writes depth as a 32-bit float TIFF)";
  }
  const TiffBytes t{bytes, bytes[0] == 'I'};
  const std::uint32_t ifd = t.Get(4, 4);
  if (!t.Has(ifd, 2)) return "damaged TIFF: its first directory is past the end of the file";
  const std::uint32_t entries = t.Get(ifd, 2);
  if (!t.Has(std::uint64_t{ifd} + 2, std::uint64_t{entries} * 12)) {
    return "damaged TIFF: its first directory runs past the end of the file";
  }
  // Defaults of TIFF 6.0 for the tags a writer may leave out.
  std::uint32_t tiff_width = 0, tiff_height = 0, bits = 1, samples = 1, format = 1;
  bool has_width = false, has_height = false, tiled = false;
  for (std::uint32_t i = 0; i < entries; ++i) {
    const std::size_t e = ifd + 2 + std::size_t{i} * 12;
    const std::uint32_t tag = t.Get(e, 2);
    const std::uint32_t type = t.Get(e + 2, 2);
    const std::uint32_t count = t.Get(e + 4, 4);
    // A single SHORT (type 3) or LONG (4) is held in the entry itself; others are not ours.
    const bool single = count == 1 && (type == 3 || type == 4);
    const std::uint32_t value = type == 3 ? t.Get(e + 8, 2) : t.Get(e + 8, 4);
    switch (tag) {
      case 256:
        if (!single) return "damaged TIFF: ImageWidth is not one integer";
        tiff_width = value;
        has_width = true;
        break;
      case 257:
        if (!single) return "damaged TIFF: ImageLength is not one integer";
        tiff_height = value;
        has_height = true;
        break;
      case 258:
        // One value per sample; more than one sample is refused below (0 = not one value).
        bits = single ? value : 0;
        break;
      case 277:
        if (!single) return "damaged TIFF: SamplesPerPixel is not one integer";
        samples = value;
        break;
      case 339:
        format = single ? value : 0;
        break;
      case 322:
      case 323:
      case 324:
      case 325:
        tiled = true;
        break;
      default:
        break;
    }
  }
  if (!has_width || !has_height) return "damaged TIFF: no image size";
  if (tiff_width != static_cast<std::uint32_t>(width) ||
      tiff_height != static_cast<std::uint32_t>(height)) {
    return std::to_string(tiff_width) + " x " + std::to_string(tiff_height) +
           " px, the camera's images are " + std::to_string(width) + " x " + std::to_string(height);
  }
  if (samples != 1) {
    return "expected one sample per pixel (depth), the file has " + std::to_string(samples);
  }
  if (bits != 32 || format != 3) {
    return "expected 32-bit float samples, the file has " + std::to_string(bits) +
           "-bit samples of format " + std::to_string(format) +
           " (1 = unsigned, 2 = signed, 3 = float)";
  }
  if (tiled) return "a tiled TIFF (the recorder writes strips)";
  return "";
}

}  // namespace

int Recording::CameraIndex(const std::string& name) const {
  for (std::size_t i = 0; i < cameras.size(); ++i) {
    if (cameras[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

// --- Recorder ----------------------------------------------------------------------------------

Recorder::Recorder(const fs::path& dir, double control_period_s) : dir_(dir) {
  if (!(std::isfinite(control_period_s) && control_period_s > 0.0)) {
    throw std::invalid_argument("Recorder: control period must be > 0 s");
  }
  std::error_code ec;
  if (fs::exists(dir_, ec) && !(fs::is_directory(dir_, ec) && fs::is_empty(dir_, ec))) {
    throw ConfigError(dir_.string() +
                      ": cannot record here: the path exists and is not an empty folder");
  }
  fs::create_directories(dir_ / "frames", ec);
  if (ec)
    throw ConfigError(dir_.string() + ": cannot create the recording folder: " + ec.message());
  recording_.control_period_s = control_period_s;
  recording_.created_by = "odil playback::Recorder";
  recording_.periods.emplace_back();
}

Period& Recorder::current() { return recording_.periods.back(); }

int Recorder::AddCamera(const robot::RgbdCamera& camera) {
  CameraInfo info;
  info.name = camera.name();
  info.mount = camera.mount();
  info.arm = camera.arm();
  info.intrinsics = camera.intrinsics();
  info.X_calibrated = camera.calibrated_extrinsics();
  if (recording_.CameraIndex(info.name) >= 0) {
    throw std::invalid_argument("Recorder: two cameras named '" + info.name + "'");
  }
  recording_.cameras.push_back(info);
  return static_cast<int>(recording_.cameras.size()) - 1;
}

void Recorder::OnJointState(const robot::JointState& state) {
  if (finished_ || current().has_joint_state) return;
  current().has_joint_state = true;
  current().joint_state = state;
}

void Recorder::OnJointCommand(robot::Arm arm, const robot::ArmJoints& q_target_rad) {
  if (!finished_) current().joint_commands.push_back({arm, q_target_rad});
}

void Recorder::OnGripperCommand(robot::Arm arm, double opening_m, double max_force_n) {
  if (!finished_) current().gripper_commands.push_back({arm, opening_m, max_force_n});
}

void Recorder::OnFrame(int camera, const camera::RgbdFrame& frame) {
  if (finished_) return;
  char suffix[32];
  std::snprintf(suffix, sizeof(suffix), "_%05zu_%zu", recording_.periods.size() - 1,
                current().frames.size());
  const std::string stem = "frames/" + FileStem(recording_.cameras[camera].name) + suffix;
  FrameRef ref{camera, stem + ".png", stem + "_depth.tiff", frame.stamp_s};
  camera::WriteRgbPng((dir_ / ref.rgb_file).string(), frame.rgb);
  // Float TIFF: the depth the controller saw, bit for bit (a 16-bit PNG would round it).
  if (!cv::imwrite((dir_ / ref.depth_file).string(), frame.depth_m,
                   {cv::IMWRITE_TIFF_COMPRESSION, 8 /* deflate */})) {
    throw ConfigError((dir_ / ref.depth_file).string() + ": could not write the depth image");
  }
  current().frames.push_back(ref);
}

void Recorder::OnStop() {
  if (!finished_) current().stop = true;
}

void Recorder::OnNextPeriod() {
  if (!finished_) recording_.periods.emplace_back();
}

void Recorder::Finish(const json& source, const json& outcome) {
  if (finished_) return;
  // A trailing period in which nothing happened is the one opened by the last wait.
  Period& last = current();
  if (recording_.periods.size() > 1 && !last.has_joint_state && last.joint_commands.empty() &&
      last.gripper_commands.empty() && last.frames.empty() && !last.stop) {
    recording_.periods.pop_back();
  }
  recording_.source = source;
  recording_.outcome = outcome;
  json j;
  j["format"] = kFormat;
  j["version"] = kRecordingFormatVersion;
  j["created_by"] = recording_.created_by;
  j["control_period_s"] = recording_.control_period_s;
  json cameras = json::array();
  for (const CameraInfo& c : recording_.cameras) {
    cameras.push_back({{"name", c.name},
                       {"mount", MountName(c.mount)},
                       {"arm", robot::ToString(c.arm)},
                       {"intrinsics", IntrinsicsToJson(c.intrinsics)},
                       {"X_calibrated", PoseToJson(c.X_calibrated)}});
  }
  j["cameras"] = cameras;
  j["source"] = source;
  j["outcome"] = outcome;
  json periods = json::array();
  for (const Period& p : recording_.periods) periods.push_back(PeriodToJson(p));
  j["periods"] = periods;
  const fs::path tmp = dir_ / (std::string(kManifest) + ".tmp");
  {
    std::ofstream out(tmp);
    out << j.dump(1) << "\n";
    out.close();
    if (!out) throw ConfigError(tmp.string() + ": could not write (permissions or disk space?)");
  }
  std::error_code ec;
  fs::rename(tmp, dir_ / kManifest, ec);
  if (ec) throw ConfigError((dir_ / kManifest).string() + ": could not write: " + ec.message());
  finished_ = true;
}

// --- Decorators --------------------------------------------------------------------------------

RecordingRobot::RecordingRobot(robot::Robot& inner, Recorder* recorder)
    : inner_(inner), recorder_(recorder) {
  if (recorder_ == nullptr) throw std::invalid_argument("RecordingRobot: null recorder");
}

robot::JointState RecordingRobot::ReadJointState() {
  robot::JointState state = inner_.ReadJointState();
  recorder_->OnJointState(state);
  return state;
}

void RecordingRobot::CommandJointTargets(robot::Arm arm, const robot::ArmJoints& q_target_rad) {
  recorder_->OnJointCommand(arm, q_target_rad);
  inner_.CommandJointTargets(arm, q_target_rad);
}

void RecordingRobot::CommandGripper(robot::Arm arm, double opening_m, double max_force_n) {
  recorder_->OnGripperCommand(arm, opening_m, max_force_n);
  inner_.CommandGripper(arm, opening_m, max_force_n);
}

void RecordingRobot::WaitForNextPeriod() {
  inner_.WaitForNextPeriod();
  recorder_->OnNextPeriod();
}

void RecordingRobot::Stop() {
  recorder_->OnStop();
  inner_.Stop();
}

RecordingCamera::RecordingCamera(robot::RgbdCamera& inner, Recorder* recorder)
    : inner_(inner), recorder_(recorder) {
  if (recorder_ == nullptr) throw std::invalid_argument("RecordingCamera: null recorder");
  index_ = recorder_->AddCamera(inner_);
}

robot::GrabStatus RecordingCamera::Grab(camera::RgbdFrame* frame) {
  const robot::GrabStatus status = inner_.Grab(frame);
  if (status.ok) recorder_->OnFrame(index_, *frame);
  return status;
}

// --- Loading -----------------------------------------------------------------------------------

Recording LoadRecording(const fs::path& dir) {
  const config::PathStatus dir_status = config::InspectPath(dir);
  if (dir_status.kind != config::PathKind::kDirectory) {
    throw ConfigError(ShownText(dir.string()) + ": not a recording folder (" +
                      (dir_status.kind == config::PathKind::kUnreadable
                           ? "it cannot be inspected: " + dir_status.error
                           : std::string("it does not exist or is not a folder")) +
                      ")");
  }
  const fs::path manifest = dir / kManifest;
  if (config::InspectPath(manifest).kind == config::PathKind::kMissing) {
    throw ConfigError(ShownText(manifest.string()) +
                      ": missing: the recording was interrupted or never finished (the manifest "
                      "is written last), or this is not a recording folder");
  }
  const std::string text = ReadWholeFile(manifest, kMaxManifestBytes);
  const Reader r(ShownText(manifest.string()));
  if (JsonNesting(text, kMaxManifestNesting) > kMaxManifestNesting) {
    r.Fail("(top level)",
           "lists and objects nested more than " + std::to_string(kMaxManifestNesting) + " deep");
  }
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {
    throw ConfigError(ShownText(manifest.string()) + ": not valid JSON: " + e.what());
  }
  if (!j.is_object()) r.Fail("(top level)", "expected an object");
  if (r.String(j, "", "format") != kFormat) {
    r.Fail("format", "expected '" + std::string(kFormat) + "'");
  }
  Recording rec;
  rec.format_version = r.Integer(j, "", "version");
  if (rec.format_version != kRecordingFormatVersion) {
    r.Fail("version", "version " + std::to_string(rec.format_version) +
                          " is not supported (this odil reads version " +
                          std::to_string(kRecordingFormatVersion) + ")");
  }
  rec.created_by = r.String(j, "", "created_by");
  rec.control_period_s = r.Number(j, "", "control_period_s");
  if (!(rec.control_period_s > 0.0 && rec.control_period_s < 10.0)) {
    r.Fail("control_period_s", "expected a period in (0, 10) s");
  }
  const json& cameras = r.Array(j, "", "cameras", kMaxCameras);
  if (cameras.empty()) r.Fail("cameras", "no cameras");
  std::set<std::string> names;
  for (std::size_t i = 0; i < cameras.size(); ++i) {
    const std::string at = Reader::Item("cameras", i);
    CameraInfo c;
    c.name = r.String(cameras[i], at, "name");
    if (c.name.empty() || !names.insert(c.name).second) {
      r.Fail(at + ".name", "empty or repeated camera name '" + ShownText(c.name) + "'");
    }
    const std::string mount = r.String(cameras[i], at, "mount");
    if (mount == "eye_to_hand") {
      c.mount = robot::CameraMount::kEyeToHand;
    } else if (mount == "eye_in_hand") {
      c.mount = robot::CameraMount::kEyeInHand;
    } else {
      r.Fail(at + ".mount", "expected eye_to_hand or eye_in_hand, got '" + ShownText(mount) + "'");
    }
    c.arm = r.Arm(cameras[i], at, "arm");
    c.intrinsics = ReadIntrinsics(r, cameras[i], at);
    c.X_calibrated = ReadPose(r, cameras[i], at, "X_calibrated");
    rec.cameras.push_back(c);
  }
  // Free-form, but objects: their readers (odil playback) look keys up in them.
  rec.source = j.contains("source") ? j["source"] : json::object();
  rec.outcome = j.contains("outcome") ? j["outcome"] : json::object();
  if (!rec.source.is_object()) r.Fail("source", "expected an object");
  if (!rec.outcome.is_object()) r.Fail("outcome", "expected an object");
  const json& periods = r.Array(j, "", "periods", kMaxPeriods);
  if (periods.empty()) r.Fail("periods", "no control periods were recorded");
  for (std::size_t i = 0; i < periods.size(); ++i) {
    rec.periods.push_back(ReadPeriod(r, periods[i], Reader::Item("periods", i), rec, dir));
  }
  return rec;
}

camera::RgbdFrame LoadFrame(const fs::path& dir, const Recording& recording, const FrameRef& ref) {
  // LoadRecording refuses a frame of an unknown camera, so this is a caller's bug.
  ODIL_CHECK(ref.camera >= 0 && ref.camera < static_cast<int>(recording.cameras.size()),
             "LoadFrame: the frame's camera index is not one of the recording's cameras");
  const CameraInfo& info = recording.cameras[ref.camera];
  const camera::Intrinsics& k = info.intrinsics;
  camera::RgbdFrame frame;
  frame.intrinsics = k;
  frame.stamp_s = ref.stamp_s;
  const std::string rgb_path = (dir / ref.rgb_file).string();
  const std::string depth_path = (dir / ref.depth_file).string();
  const std::string camera_text = " (camera '" + ShownText(info.name) + "')";
  try {
    // The size first, from the PNG header: a file declaring another size is refused before
    // its pixels are allocated.
    const cv::Size size = camera::ReadPngSize(rgb_path);
    if (size.width != k.width || size.height != k.height) {
      throw ConfigError(ShownText(rgb_path) + ": " + std::to_string(size.width) + " x " +
                        std::to_string(size.height) + " px, the camera's images are " +
                        std::to_string(k.width) + " x " + std::to_string(k.height) + camera_text);
    }
    frame.rgb = camera::ReadRgbPng(rgb_path);
  } catch (const std::runtime_error& e) {
    if (dynamic_cast<const ConfigError*>(&e) != nullptr) throw;
    throw ConfigError(std::string(e.what()) + camera_text);
  }
  // A frame is at most kMaxImagePixels float pixels; allow the TIFF's directories and strip
  // tables on top, and as much again for a compressed file that did not shrink.
  const std::uintmax_t max_depth_bytes =
      2 * 4 * static_cast<std::uintmax_t>(k.width) * static_cast<std::uintmax_t>(k.height) +
      (std::uintmax_t{1} << 20);
  std::string bytes = ReadWholeFile(depth_path, max_depth_bytes);
  const std::string problem = DepthTiffProblem(bytes, k.width, k.height);
  if (!problem.empty()) throw ConfigError(ShownText(depth_path) + ": " + problem + camera_text);
  try {
    // Decoded from the bytes checked above, not by opening the file again.
    const cv::Mat buffer(1, static_cast<int>(bytes.size()), CV_8UC1, bytes.data());
    frame.depth_m = cv::imdecode(buffer, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    throw ConfigError(ShownText(depth_path) + ": could not be decoded: " + e.what());
  }
  if (frame.depth_m.empty()) {
    throw ConfigError(ShownText(depth_path) + ": could not be decoded (a damaged TIFF?)");
  }
  if (frame.depth_m.type() != CV_32FC1) {
    throw ConfigError(ShownText(depth_path) +
                      ": expected a 32-bit float single-channel depth image, got " +
                      camera::DescribeType(frame.depth_m));
  }
  std::string why;
  if (!camera::ValidateFrame(frame, &why)) {
    throw ConfigError(ShownText(rgb_path) + ": does not match camera '" + ShownText(info.name) +
                      "' (" + why + ")");
  }
  // Perception lifts every pixel with depth > 0 and checks that it is finite (camera::Lift): an
  // infinite pixel would abort it, a NaN or negative one would be silently skipped.
  for (int v = 0; v < frame.depth_m.rows; ++v) {
    const float* z = frame.depth_m.ptr<float>(v);
    for (int u = 0; u < frame.depth_m.cols; ++u) {
      if (!(std::isfinite(z[u]) && z[u] >= 0.0f)) {
        throw ConfigError(ShownText(depth_path) + ": depth " + std::to_string(z[u]) +
                          " m at pixel (u=" + std::to_string(u) + ", v=" + std::to_string(v) +
                          "): expected finite metres >= 0 (0 = invalid)");
      }
    }
  }
  return frame;
}

}  // namespace odil::playback
