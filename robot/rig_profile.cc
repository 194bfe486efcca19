#include "robot/rig_profile.h"

#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include "robot/internal/placeholders.h"
#include "robot/internal/status_macros.h"
#include "robot/internal/yaml_reader.h"

#ifndef ANTHESIS_RESOURCE_DIR
#define ANTHESIS_RESOURCE_DIR "resources"
#endif

namespace anthesis::robot {

namespace fs = std::filesystem;
using internal::YamlReader;

const char* AxisUnitsName(AxisUnits units) {
  return units == AxisUnits::kMillimetres ? "mm" : "deg";
}

const char* ControllerRoleName(ControllerRole role) {
  return role == ControllerRole::kGantry ? "gantry" : "arm";
}

const char* GrblFlavourName(GrblFlavour flavour) {
  switch (flavour) {
    case GrblFlavour::kGrbl: return "grbl";
    case GrblFlavour::kGrblHal: return "grblhal";
    case GrblFlavour::kFluidNc: return "fluidnc";
  }
  return "grbl";
}

const char* CameraMountName(CameraMount mount) {
  return mount == CameraMount::kCarriage ? "carriage" : "gantry";
}

int GrblAxisIndex(char letter) {
  const char* at = std::strchr(kGrblAxisOrder, letter);
  return (at == nullptr || letter == '\0') ? -1 : static_cast<int>(at - kGrblAxisOrder);
}

const AxisProfile* ControllerProfile::FindAxis(char letter) const {
  for (const auto& axis : axes) {
    if (axis.letter == letter) return &axis;
  }
  return nullptr;
}

const ControllerProfile* RigProfile::FindController(const std::string& name) const {
  for (const auto& c : controllers) {
    if (c.name == name) return &c;
  }
  return nullptr;
}

const CameraProfile* RigProfile::FindCamera(const std::string& name) const {
  for (const auto& c : cameras) {
    if (c.name == name) return &c;
  }
  return nullptr;
}

Expected<Rigid3> RigProfile::RightFromLeft() const {
  if (!stereo) return MakeError(ErrorCode::kNotFound, "rig '" + name + "' has no stereo section");
  const CameraProfile* left = FindCamera(stereo->left);
  const CameraProfile* right = FindCamera(stereo->right);
  if (left == nullptr || right == nullptr) {
    return MakeError(ErrorCode::kNotFound, "stereo cameras not found in rig '" + name + "'");
  }
  if (left->mount != right->mount) {
    return MakeError(ErrorCode::kUnsupported,
                     "stereo cameras on different mounts (" + std::string(CameraMountName(left->mount)) +
                         ", " + CameraMountName(right->mount) + ")");
  }
  return right->camera_from_mount * left->camera_from_mount.Inverse();
}

namespace {

// A number as a person writes it (-1200, 48.49), for messages.
std::string Num(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.6g", value);
  return buffer;
}

Expected<AxisUnits> ParseUnits(const YamlReader& r, const std::string& key) {
  auto text = r.String(key);
  if (!text.ok()) return text.error();
  if (*text == "mm") return AxisUnits::kMillimetres;
  if (*text == "deg") return AxisUnits::kDegrees;
  return r.Fail(key, "expected mm or deg, got '" + *text + "'");
}

Status RequirePositive(const YamlReader& r, const std::string& key, double value) {
  if (!(value > 0.0)) return r.Fail(key, "must be positive, got " + Num(value));
  return Status::Ok();
}

Expected<AxisProfile> ParseAxis(const YamlReader& r, ControllerRole role, bool* has_range) {
  ANTHESIS_RETURN_IF_ERROR(r.OnlyKeys({"letter", "units", "min", "max", "max_rate", "acceleration",
                                       "homing_direction", "steps_per_unit"}));
  AxisProfile axis;
  std::string letter;
  ASSIGN_OR_RETURN(letter, r.String("letter"));
  if (letter.size() != 1 || GrblAxisIndex(letter[0]) < 0) {
    return r.Fail("letter", "expected one of " + std::string(kGrblAxisOrder) + ", got '" + letter + "'");
  }
  axis.letter = letter[0];
  ASSIGN_OR_RETURN(axis.units, ParseUnits(r, "units"));
  *has_range = r.Has("min") || r.Has("max");
  if (*has_range || role == ControllerRole::kGantry) {
    ASSIGN_OR_RETURN(axis.min, r.Number("min"));
    ASSIGN_OR_RETURN(axis.max, r.Number("max"));
    if (!(axis.max > axis.min)) {
      return r.Fail("max", "must be greater than min (" + Num(axis.min) + ")");
    }
  }
  ASSIGN_OR_RETURN(axis.max_rate, r.Number("max_rate"));
  ANTHESIS_RETURN_IF_ERROR(RequirePositive(r, "max_rate", axis.max_rate));
  ASSIGN_OR_RETURN(axis.acceleration, r.Number("acceleration"));
  ANTHESIS_RETURN_IF_ERROR(RequirePositive(r, "acceleration", axis.acceleration));
  std::string direction;
  ASSIGN_OR_RETURN(direction, r.String("homing_direction", "positive"));
  if (direction != "positive" && direction != "negative") {
    return r.Fail("homing_direction", "expected positive or negative, got '" + direction + "'");
  }
  axis.homing_positive = direction == "positive";
  ASSIGN_OR_RETURN(axis.steps_per_unit, r.Number("steps_per_unit", 80.0));
  ANTHESIS_RETURN_IF_ERROR(RequirePositive(r, "steps_per_unit", axis.steps_per_unit));
  return axis;
}

Expected<HomingProfile> ParseHoming(const YamlReader& r) {
  ANTHESIS_RETURN_IF_ERROR(r.OnlyKeys({"enabled", "required", "seek_rate", "locate_rate", "pulloff",
                                       "debounce_ms", "timeout_s"}));
  HomingProfile h;
  ASSIGN_OR_RETURN(h.enabled, r.Bool("enabled", h.enabled));
  ASSIGN_OR_RETURN(h.required, r.Bool("required", h.enabled));
  if (h.required && !h.enabled) return r.Fail("required", "homing cannot be required when disabled");
  ASSIGN_OR_RETURN(h.seek_rate, r.Number("seek_rate", h.seek_rate));
  ANTHESIS_RETURN_IF_ERROR(RequirePositive(r, "seek_rate", h.seek_rate));
  ASSIGN_OR_RETURN(h.locate_rate, r.Number("locate_rate", h.locate_rate));
  ANTHESIS_RETURN_IF_ERROR(RequirePositive(r, "locate_rate", h.locate_rate));
  ASSIGN_OR_RETURN(h.pulloff, r.Number("pulloff", h.pulloff));
  if (h.pulloff < 0.0) return r.Fail("pulloff", "must not be negative");
  ASSIGN_OR_RETURN(h.debounce_ms, r.Integer("debounce_ms", h.debounce_ms));
  if (h.debounce_ms < 0 || h.debounce_ms > 10000) return r.Fail("debounce_ms", "must be in 0..10000");
  ASSIGN_OR_RETURN(h.timeout_s, r.Number("timeout_s", h.timeout_s));
  ANTHESIS_RETURN_IF_ERROR(RequirePositive(r, "timeout_s", h.timeout_s));
  return h;
}

Expected<JogProfile> ParseJog(const YamlReader& r) {
  ANTHESIS_RETURN_IF_ERROR(r.OnlyKeys({"max_rate", "step_sizes", "heartbeat_timeout_ms"}));
  JogProfile j;
  ASSIGN_OR_RETURN(j.max_rate, r.Number("max_rate", j.max_rate));
  ANTHESIS_RETURN_IF_ERROR(RequirePositive(r, "max_rate", j.max_rate));
  if (r.Has("step_sizes")) {
    ASSIGN_OR_RETURN(j.step_sizes, r.Numbers("step_sizes"));
    for (double s : j.step_sizes) {
      if (!(s > 0.0)) return r.Fail("step_sizes", "every step size must be positive");
    }
  }
  ASSIGN_OR_RETURN(j.heartbeat_timeout_ms, r.Integer("heartbeat_timeout_ms", j.heartbeat_timeout_ms));
  if (j.heartbeat_timeout_ms < 20 || j.heartbeat_timeout_ms > 2000) {
    return r.Fail("heartbeat_timeout_ms", "must be in 20..2000 ms");
  }
  return j;
}

Expected<ControllerProfile> ParseController(const YamlReader& r, const std::string& name) {
  ANTHESIS_RETURN_IF_ERROR(r.OnlyKeys({"role", "port", "baud", "flavour", "rx_buffer_bytes",
                                       "status_poll_hz", "response_timeout_s", "soft_limits",
                                       "hard_limits", "junction_deviation_mm", "axes", "homing",
                                       "jog"}));
  ControllerProfile c;
  c.name = name;
  std::string role;
  ASSIGN_OR_RETURN(role, r.String("role"));
  if (role == "gantry") {
    c.role = ControllerRole::kGantry;
  } else if (role == "arm") {
    c.role = ControllerRole::kArm;
  } else {
    return r.Fail("role", "expected gantry or arm, got '" + role + "'");
  }
  ASSIGN_OR_RETURN(c.port, r.String("port"));
  if (c.port.empty()) return r.Fail("port", "must not be empty (a device path or sim)");
  ASSIGN_OR_RETURN(c.baud, r.Integer("baud", c.baud));
  if (c.baud < 50 || c.baud > 4000000) return r.Fail("baud", "must be in 50..4000000");
  std::string flavour;
  ASSIGN_OR_RETURN(flavour, r.String("flavour", "grbl"));
  if (flavour == "grbl") {
    c.flavour = GrblFlavour::kGrbl;
  } else if (flavour == "grblhal") {
    c.flavour = GrblFlavour::kGrblHal;
  } else if (flavour == "fluidnc") {
    c.flavour = GrblFlavour::kFluidNc;
  } else {
    return r.Fail("flavour", "expected grbl, grblhal or fluidnc, got '" + flavour + "'");
  }
  ASSIGN_OR_RETURN(c.rx_buffer_bytes, r.Integer("rx_buffer_bytes", c.rx_buffer_bytes));
  if (c.rx_buffer_bytes < 64 || c.rx_buffer_bytes > 65536) {
    return r.Fail("rx_buffer_bytes", "must be in 64..65536");
  }
  ASSIGN_OR_RETURN(c.status_poll_hz, r.Number("status_poll_hz", c.status_poll_hz));
  if (!(c.status_poll_hz >= 0.5 && c.status_poll_hz <= 50.0)) {
    return r.Fail("status_poll_hz", "must be in 0.5..50 Hz");
  }
  ASSIGN_OR_RETURN(c.response_timeout_s, r.Number("response_timeout_s", c.response_timeout_s));
  ANTHESIS_RETURN_IF_ERROR(RequirePositive(r, "response_timeout_s", c.response_timeout_s));
  ASSIGN_OR_RETURN(c.soft_limits, r.Bool("soft_limits", c.soft_limits));
  ASSIGN_OR_RETURN(c.hard_limits, r.Bool("hard_limits", c.hard_limits));
  ASSIGN_OR_RETURN(c.junction_deviation_mm, r.Number("junction_deviation_mm", c.junction_deviation_mm));
  ANTHESIS_RETURN_IF_ERROR(RequirePositive(r, "junction_deviation_mm", c.junction_deviation_mm));

  std::vector<YamlReader> axes;
  ASSIGN_OR_RETURN(axes, r.Sequence("axes"));
  if (axes.empty()) return r.Fail("axes", "needs at least one axis");
  int last_index = -1;
  for (const auto& a : axes) {
    bool has_range = false;
    AxisProfile axis;
    ASSIGN_OR_RETURN(axis, ParseAxis(a, c.role, &has_range));
    const int index = GrblAxisIndex(axis.letter);
    if (index <= last_index) {
      return a.Fail("letter", std::string("axis ") + axis.letter +
                                  " is repeated or out of GRBL order (" + kGrblAxisOrder + ")");
    }
    last_index = index;
    if (c.role == ControllerRole::kGantry && axis.units != AxisUnits::kMillimetres) {
      return a.Fail("units", "a gantry's axes are linear (mm)");
    }
    c.axes.push_back(axis);
  }
  if (c.role == ControllerRole::kArm && c.axes.size() != 6) {
    return r.Fail("axes", "an arm controller needs 6 joint axes, got " + std::to_string(c.axes.size()));
  }
  if (r.Has("homing")) {
    auto h = r.Map("homing");
    if (!h.ok()) return h.error();
    ASSIGN_OR_RETURN(c.homing, ParseHoming(*h));
  }
  if (r.Has("jog")) {
    auto j = r.Map("jog");
    if (!j.ok()) return j.error();
    ASSIGN_OR_RETURN(c.jog, ParseJog(*j));
  }
  if (c.soft_limits && !c.homing.enabled) {
    return r.Fail("soft_limits", "GRBL needs homing enabled for soft limits (error:10)");
  }
  return c;
}

Expected<EndEffectorProfile> ParseEndEffector(const YamlReader& r) {
  ANTHESIS_RETURN_IF_ERROR(r.OnlyKeys({"kind", "controller", "parameters", "actions", "sequences",
                                       "carriage_from_tool"}));
  EndEffectorProfile e;
  ASSIGN_OR_RETURN(e.kind, r.String("kind"));
  if (e.kind != "spray_nozzle" && e.kind != "picking_head") {
    return r.Fail("kind", "expected spray_nozzle or picking_head, got '" + e.kind + "'");
  }
  ASSIGN_OR_RETURN(e.controller, r.String("controller"));
  if (r.Has("parameters")) {
    auto p = r.Map("parameters");
    if (!p.ok()) return p.error();
    for (const auto& key : p->Keys()) {
      double v = 0.0;
      ASSIGN_OR_RETURN(v, p->Number(key));
      if (v < 0.0) return p->Fail(key, "must not be negative");
      e.parameters[key] = v;
    }
  }
  auto actions = r.Map("actions");
  if (!actions.ok()) return actions.error();
  for (const auto& name : actions->Keys()) {
    std::vector<std::string> lines;
    ASSIGN_OR_RETURN(lines, actions->Strings(name));
    if (lines.empty()) return actions->Fail(name, "an action needs at least one line");
    for (const auto& line : lines) {
      for (const internal::Placeholder& p : internal::FindPlaceholders(line)) {
        if (e.parameters.count(p.name) == 0) {
          return actions->Fail(name, "line '" + line + "' uses unknown parameter {" + p.name + "}");
        }
      }
    }
    e.actions[name] = lines;
  }
  if (e.actions.empty()) return r.Fail("actions", "needs at least one action");
  if (r.Has("sequences")) {
    auto s = r.Map("sequences");
    if (!s.ok()) return s.error();
    for (const auto& name : s->Keys()) {
      std::vector<std::string> steps;
      ASSIGN_OR_RETURN(steps, s->Strings(name));
      for (const auto& step : steps) {
        if (e.actions.count(step) == 0) return s->Fail(name, "unknown action '" + step + "'");
      }
      e.sequences[name] = steps;
    }
  }
  if (r.Has("carriage_from_tool")) {
    ASSIGN_OR_RETURN(e.carriage_from_tool, r.Transform("carriage_from_tool"));
  }
  return e;
}

Expected<calibration::CameraModel> ParseIntrinsics(const YamlReader& r, int width, int height) {
  ANTHESIS_RETURN_IF_ERROR(r.OnlyKeys({"fx", "fy", "cx", "cy", "lens", "distortion"}));
  calibration::CameraModel m;
  m.width = width;
  m.height = height;
  ASSIGN_OR_RETURN(m.fx, r.Number("fx"));
  ASSIGN_OR_RETURN(m.fy, r.Number("fy"));
  ASSIGN_OR_RETURN(m.cx, r.Number("cx"));
  ASSIGN_OR_RETURN(m.cy, r.Number("cy"));
  std::string lens;
  ASSIGN_OR_RETURN(lens, r.String("lens", "pinhole5"));
  auto model = calibration::ParseLensModel(lens);
  if (!model.ok()) return r.Fail("lens", model.error().message);
  m.lens = *model;
  ASSIGN_OR_RETURN(m.distortion, r.Numbers("distortion", calibration::DistortionCount(m.lens)));
  const Status valid = m.Validate();
  if (!valid.ok()) return r.Fail("", valid.error().message);
  return m;
}

Expected<CameraProfile> ParseCamera(const YamlReader& r, const fs::path& base_dir) {
  ANTHESIS_RETURN_IF_ERROR(r.OnlyKeys({"name", "source", "width", "height", "intrinsics",
                                       "calibration_file", "camera_from_carriage",
                                       "camera_from_gantry", "carriage_from_camera",
                                       "gantry_from_camera"}));
  CameraProfile c;
  ASSIGN_OR_RETURN(c.name, r.String("name"));
  ASSIGN_OR_RETURN(c.source, r.String("source", c.source));
  ASSIGN_OR_RETURN(c.width, r.Integer("width"));
  ASSIGN_OR_RETURN(c.height, r.Integer("height"));
  if (c.width < 16 || c.height < 16 || c.width > 20000 || c.height > 20000) {
    return r.Fail("width", "image size " + std::to_string(c.width) + "x" + std::to_string(c.height) +
                               " is out of range");
  }
  const bool inline_k = r.Has("intrinsics");
  const bool file_k = r.Has("calibration_file");
  if (inline_k == file_k) return r.Fail("", "give exactly one of intrinsics, calibration_file");
  if (inline_k) {
    auto k = r.Map("intrinsics");
    if (!k.ok()) return k.error();
    ASSIGN_OR_RETURN(c.intrinsics, ParseIntrinsics(*k, c.width, c.height));
  } else {
    std::string file;
    ASSIGN_OR_RETURN(file, r.String("calibration_file"));
    fs::path p(file);
    if (p.is_relative()) p = base_dir / p;
    c.calibration_file = p.lexically_normal();
  }
  struct MountKey {
    const char* key;
    CameraMount mount;
    bool inverse;
  };
  const MountKey keys[] = {{"camera_from_carriage", CameraMount::kCarriage, false},
                           {"carriage_from_camera", CameraMount::kCarriage, true},
                           {"camera_from_gantry", CameraMount::kGantry, false},
                           {"gantry_from_camera", CameraMount::kGantry, true}};
  int found = 0;
  for (const auto& k : keys) {
    if (!r.Has(k.key)) continue;
    ++found;
    Rigid3 t;
    ASSIGN_OR_RETURN(t, r.Transform(k.key));
    c.camera_from_mount = k.inverse ? t.Inverse() : t;
    c.mount = k.mount;
  }
  if (found != 1) {
    return r.Fail("", "give exactly one mounting: camera_from_carriage, camera_from_gantry "
                      "(or their inverses carriage_from_camera, gantry_from_camera)");
  }
  return c;
}

Expected<std::string> ReadFile(const fs::path& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) return MakeError(ErrorCode::kNotFound, path.string() + ": no such file");
  if (fs::is_directory(path, ec)) return MakeError(ErrorCode::kInvalidArgument, path.string() + ": is a directory");
  std::ifstream in(path);
  if (!in) return MakeError(ErrorCode::kIoError, path.string() + ": cannot open");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

Expected<YAML::Node> ParseYaml(const std::string& text, const std::string& source) {
  try {
    YAML::Node root = YAML::Load(text);
    if (!root.IsMap()) return MakeError(ErrorCode::kParseError, source + ": expected a YAML map at the top");
    return root;
  } catch (const YAML::Exception& e) {
    return MakeError(ErrorCode::kParseError,
                     source + ":" + std::to_string(e.mark.line + 1) + ": malformed YAML: " + e.msg);
  }
}

Expected<ArmProfile> ParseArm(const YamlReader& r) {
  ANTHESIS_RETURN_IF_ERROR(r.OnlyKeys({"name", "kinematics", "dh_convention", "joints",
                                       "flange_from_tool", "ready_joints_deg"}));
  ArmProfile arm;
  ASSIGN_OR_RETURN(arm.name, r.String("name"));
  std::string kind;
  ASSIGN_OR_RETURN(kind, r.String("kinematics", "dh"));
  if (kind == "ur") {
    arm.ik = IkKind::kUrAnalytic;
  } else if (kind == "dh") {
    arm.ik = IkKind::kNumeric;
  } else {
    return r.Fail("kinematics", "expected ur or dh, got '" + kind + "'");
  }
  std::string convention;
  ASSIGN_OR_RETURN(convention, r.String("dh_convention", "standard"));
  if (convention != "standard") {
    return r.Fail("dh_convention", "only standard (distal) DH tables are supported, got '" + convention + "'");
  }
  std::vector<YamlReader> joints;
  ASSIGN_OR_RETURN(joints, r.Sequence("joints"));
  if (joints.size() != 6) return r.Fail("joints", "expected 6 joints, got " + std::to_string(joints.size()));
  for (size_t i = 0; i < 6; ++i) {
    const YamlReader& j = joints[i];
    ANTHESIS_RETURN_IF_ERROR(j.OnlyKeys({"name", "a", "alpha", "d", "theta_offset", "min", "max",
                                         "max_rate_deg_s"}));
    DhJoint& dh = arm.joints[i];
    ASSIGN_OR_RETURN(dh.name, j.String("name", "joint" + std::to_string(i + 1)));
    ASSIGN_OR_RETURN(dh.a_mm, j.Number("a"));
    ASSIGN_OR_RETURN(dh.alpha_deg, j.Number("alpha"));
    ASSIGN_OR_RETURN(dh.d_mm, j.Number("d"));
    ASSIGN_OR_RETURN(dh.theta_offset_deg, j.Number("theta_offset", 0.0));
    ASSIGN_OR_RETURN(dh.min_deg, j.Number("min"));
    ASSIGN_OR_RETURN(dh.max_deg, j.Number("max"));
    if (!(dh.max_deg > dh.min_deg)) return j.Fail("max", "must be greater than min");
    if (dh.max_deg - dh.min_deg > 720.0) return j.Fail("max", "joint range wider than 720 deg");
    ASSIGN_OR_RETURN(dh.max_rate_deg_s, j.Number("max_rate_deg_s", dh.max_rate_deg_s));
    ANTHESIS_RETURN_IF_ERROR(RequirePositive(j, "max_rate_deg_s", dh.max_rate_deg_s));
  }
  if (arm.ik == IkKind::kUrAnalytic) {
    // The analytic solver assumes UR's structure: alpha = 90, 0, 0, 90, -90, 0 and a1 = a4 = a5 = a6 = 0.
    const double alphas[6] = {90, 0, 0, 90, -90, 0};
    for (int i = 0; i < 6; ++i) {
      const auto& dh = arm.joints[i];
      const bool a_zero = (i == 1 || i == 2) || std::fabs(dh.a_mm) < 1e-9;
      const bool d_zero = (i != 1 && i != 2) || std::fabs(dh.d_mm) < 1e-9;
      if (std::fabs(dh.alpha_deg - alphas[i]) > 1e-6 || !a_zero || !d_zero) {
        return r.Fail("kinematics", "joint " + std::to_string(i + 1) +
                                        " does not match a UR-type wrist; use kinematics: dh");
      }
    }
  }
  ASSIGN_OR_RETURN(arm.flange_from_tool, r.Transform("flange_from_tool"));
  std::vector<double> ready;
  ASSIGN_OR_RETURN(ready, r.Numbers("ready_joints_deg", 6));
  for (int i = 0; i < 6; ++i) {
    if (ready[i] < arm.joints[i].min_deg || ready[i] > arm.joints[i].max_deg) {
      return r.Fail("ready_joints_deg", "joint " + std::to_string(i + 1) + " is outside its limits");
    }
    arm.ready_joints_deg[i] = ready[i];
  }
  return arm;
}

Expected<ArmMount> ParseArmMount(const YamlReader& r, const fs::path& base_dir) {
  ANTHESIS_RETURN_IF_ERROR(r.OnlyKeys({"profile", "controller", "axis_signs", "axis_offsets_deg",
                                       "carriage_from_base"}));
  ArmMount mount;
  std::string file;
  ASSIGN_OR_RETURN(file, r.String("profile"));
  fs::path p(file);
  if (p.is_relative()) p = base_dir / p;
  auto arm = LoadArmProfile(p.lexically_normal());
  if (!arm.ok()) return r.Fail("profile", arm.error().message);
  mount.arm = std::move(arm).value();
  ASSIGN_OR_RETURN(mount.controller, r.String("controller"));
  if (r.Has("axis_signs")) {
    std::vector<double> signs;
    ASSIGN_OR_RETURN(signs, r.Numbers("axis_signs", 6));
    for (int i = 0; i < 6; ++i) {
      if (signs[i] != 1.0 && signs[i] != -1.0) return r.Fail("axis_signs", "each sign is 1 or -1");
      mount.axis_signs[i] = signs[i];
    }
  }
  if (r.Has("axis_offsets_deg")) {
    std::vector<double> offsets;
    ASSIGN_OR_RETURN(offsets, r.Numbers("axis_offsets_deg", 6));
    for (int i = 0; i < 6; ++i) mount.axis_offsets_deg[i] = offsets[i];
  }
  ASSIGN_OR_RETURN(mount.carriage_from_base, r.Transform("carriage_from_base"));
  return mount;
}

// Fills the arm controller's axis ranges from the joint limits (joint = sign * axis + offset).
Status ApplyArmLimits(const ArmMount& mount, ControllerProfile& controller, bool ranges_given,
                      const std::string& source) {
  for (int i = 0; i < 6; ++i) {
    const DhJoint& j = mount.arm.joints[i];
    const double a = (j.min_deg - mount.axis_offsets_deg[i]) * mount.axis_signs[i];
    const double b = (j.max_deg - mount.axis_offsets_deg[i]) * mount.axis_signs[i];
    AxisProfile& axis = controller.axes[i];
    if (!ranges_given) {
      axis.min = std::min(a, b);
      axis.max = std::max(a, b);
    } else if (axis.min < std::min(a, b) - 1e-9 || axis.max > std::max(a, b) + 1e-9) {
      return MakeError(ErrorCode::kInvalidArgument,
                       source + ": controllers." + controller.name + ": axis " + axis.letter +
                           " range exceeds joint " + std::to_string(i + 1) + "'s limits");
    }
    if (axis.units != AxisUnits::kDegrees) {
      return MakeError(ErrorCode::kInvalidArgument, source + ": controllers." + controller.name +
                                                        ": arm joint axes are in deg");
    }
  }
  return Status::Ok();
}

}  // namespace

Expected<ArmProfile> ParseArmProfile(const std::string& yaml_text, const std::string& source_name) {
  auto root = ParseYaml(yaml_text, source_name);
  if (!root.ok()) return root.error();
  return ParseArm(YamlReader(*root, source_name, ""));
}

Expected<ArmProfile> LoadArmProfile(const fs::path& path) {
  auto text = ReadFile(path);
  if (!text.ok()) return text.error();
  auto arm = ParseArmProfile(*text, path.string());
  if (arm.ok()) arm->source = path;
  return arm;
}

Expected<RigProfile> ParseRigProfile(const std::string& yaml_text, const fs::path& base_dir,
                                     const std::string& source_name) {
  auto root_node = ParseYaml(yaml_text, source_name);
  if (!root_node.ok()) return root_node.error();
  const YamlReader root(*root_node, source_name, "");
  // Unknown top-level sections are left for other modules (e.g. a scene); known ones are strict.
  RigProfile rig;
  ASSIGN_OR_RETURN(rig.name, root.String("name"));
  ASSIGN_OR_RETURN(rig.description, root.String("description", ""));

  auto controllers = root.Map("controllers");
  if (!controllers.ok()) return controllers.error();
  std::map<std::string, bool> arm_ranges_given;
  for (const auto& name : controllers->Keys()) {
    auto c = controllers->Map(name);
    if (!c.ok()) return c.error();
    ControllerProfile profile;
    ASSIGN_OR_RETURN(profile, ParseController(*c, name));
    auto axes = c->Sequence("axes");
    bool given = false;
    for (const auto& a : *axes) given = given || a.Has("min") || a.Has("max");
    arm_ranges_given[name] = given;
    rig.controllers.push_back(std::move(profile));
  }
  if (rig.controllers.empty()) return controllers->Fail("", "needs at least one controller");

  if (root.Has("arm")) {
    auto a = root.Map("arm");
    if (!a.ok()) return a.error();
    ArmMount mount;
    ASSIGN_OR_RETURN(mount, ParseArmMount(*a, base_dir));
    ControllerProfile* controller = nullptr;
    for (auto& c : rig.controllers) {
      if (c.name == mount.controller) controller = &c;
    }
    if (controller == nullptr || controller->role != ControllerRole::kArm) {
      return a->Fail("controller", "'" + mount.controller + "' is not an arm controller of this rig");
    }
    ANTHESIS_RETURN_IF_ERROR(
        ApplyArmLimits(mount, *controller, arm_ranges_given[controller->name], source_name));
    rig.arm = std::move(mount);
  }
  for (const auto& c : rig.controllers) {
    if (c.role == ControllerRole::kArm && !rig.arm) {
      return MakeError(ErrorCode::kInvalidArgument,
                       source_name + ": controllers." + c.name + ": an arm controller needs an arm: section");
    }
  }

  if (root.Has("end_effector")) {
    auto e = root.Map("end_effector");
    if (!e.ok()) return e.error();
    EndEffectorProfile effector;
    ASSIGN_OR_RETURN(effector, ParseEndEffector(*e));
    if (rig.FindController(effector.controller) == nullptr) {
      return e->Fail("controller", "unknown controller '" + effector.controller + "'");
    }
    rig.end_effector = std::move(effector);
  }

  if (root.Has("cameras")) {
    std::vector<YamlReader> cameras;
    ASSIGN_OR_RETURN(cameras, root.Sequence("cameras"));
    for (const auto& c : cameras) {
      CameraProfile camera;
      ASSIGN_OR_RETURN(camera, ParseCamera(c, base_dir));
      if (rig.FindCamera(camera.name) != nullptr) return c.Fail("name", "camera name repeated");
      rig.cameras.push_back(std::move(camera));
    }
  }

  if (root.Has("stereo")) {
    auto s = root.Map("stereo");
    if (!s.ok()) return s.error();
    ANTHESIS_RETURN_IF_ERROR(s->OnlyKeys({"left", "right", "baseline_mm"}));
    StereoProfile stereo;
    ASSIGN_OR_RETURN(stereo.left, s->String("left"));
    ASSIGN_OR_RETURN(stereo.right, s->String("right"));
    ASSIGN_OR_RETURN(stereo.baseline_mm, s->Number("baseline_mm"));
    ANTHESIS_RETURN_IF_ERROR(RequirePositive(*s, "baseline_mm", stereo.baseline_mm));
    if (rig.FindCamera(stereo.left) == nullptr) return s->Fail("left", "unknown camera '" + stereo.left + "'");
    if (rig.FindCamera(stereo.right) == nullptr) return s->Fail("right", "unknown camera '" + stereo.right + "'");
    if (stereo.left == stereo.right) return s->Fail("right", "left and right are the same camera");
    rig.stereo = stereo;
    auto right_from_left = rig.RightFromLeft();
    if (!right_from_left.ok()) return s->Fail("", right_from_left.error().message);
    const double measured = right_from_left->translation.norm();
    if (std::fabs(measured - stereo.baseline_mm) > 0.5) {
      return s->Fail("baseline_mm", "the mountings put the cameras " + Num(measured) +
                                        " mm apart, not " + Num(stereo.baseline_mm));
    }
  }

  if (root.Has("pollination")) {
    auto p = root.Map("pollination");
    if (!p.ok()) return p.error();
    ANTHESIS_RETURN_IF_ERROR(p->OnlyKeys({"standoff_mm", "approach_distance_mm", "approach_steps",
                                          "clearance_mm", "two_view_baseline_mm"}));
    PollinationProfile pp;
    ASSIGN_OR_RETURN(pp.standoff_mm, p->Number("standoff_mm", pp.standoff_mm));
    ANTHESIS_RETURN_IF_ERROR(RequirePositive(*p, "standoff_mm", pp.standoff_mm));
    ASSIGN_OR_RETURN(pp.approach_distance_mm, p->Number("approach_distance_mm", pp.approach_distance_mm));
    if (pp.approach_distance_mm < 0.0) return p->Fail("approach_distance_mm", "must not be negative");
    ASSIGN_OR_RETURN(pp.approach_steps, p->Integer("approach_steps", pp.approach_steps));
    if (pp.approach_steps < 1 || pp.approach_steps > 1000) return p->Fail("approach_steps", "must be in 1..1000");
    ASSIGN_OR_RETURN(pp.clearance_mm, p->Number("clearance_mm", pp.clearance_mm));
    if (pp.clearance_mm < 0.0) return p->Fail("clearance_mm", "must not be negative");
    ASSIGN_OR_RETURN(pp.two_view_baseline_mm, p->Number("two_view_baseline_mm", pp.two_view_baseline_mm));
    ANTHESIS_RETURN_IF_ERROR(RequirePositive(*p, "two_view_baseline_mm", pp.two_view_baseline_mm));
    rig.pollination = pp;
  }

  if (root.Has("picking")) {
    auto p = root.Map("picking");
    if (!p.ok()) return p.error();
    ANTHESIS_RETURN_IF_ERROR(p->OnlyKeys({"approach_height_mm", "lift_mm", "bin_position_mm"}));
    PickingProfile pk;
    ASSIGN_OR_RETURN(pk.approach_height_mm, p->Number("approach_height_mm", pk.approach_height_mm));
    ASSIGN_OR_RETURN(pk.lift_mm, p->Number("lift_mm", pk.lift_mm));
    if (p->Has("bin_position_mm")) {
      std::vector<double> bin;
      ASSIGN_OR_RETURN(bin, p->Numbers("bin_position_mm", 3));
      pk.bin_position_mm = Eigen::Vector3d(bin[0], bin[1], bin[2]);
    }
    rig.picking = pk;
  }
  return rig;
}

Expected<RigProfile> LoadRigProfile(const fs::path& path) {
  auto text = ReadFile(path);
  if (!text.ok()) return text.error();
  auto rig = ParseRigProfile(*text, path.parent_path(), path.string());
  if (rig.ok()) rig->source = path;
  return rig;
}

fs::path ResourceDir() {
  const char* env = std::getenv("ANTHESIS_RESOURCE_DIR");
  if (env != nullptr && *env != '\0') return fs::path(env);
  return fs::path(ANTHESIS_RESOURCE_DIR);
}

fs::path RigProfilePath(const std::string& name_or_path) {
  const bool plain_name = name_or_path.find('/') == std::string::npos &&
                          name_or_path.find('.') == std::string::npos && !name_or_path.empty();
  if (plain_name) return ResourceDir() / "rigs" / (name_or_path + ".yaml");
  return fs::path(name_or_path);
}

}  // namespace anthesis::robot
