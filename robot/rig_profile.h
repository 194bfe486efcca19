// Rig profiles: the YAML description of one machine (resources/rigs/*.yaml) and of its arm
// (resources/arms/*.yaml): controllers (port, baud, axes, units, soft limits, speeds,
// accelerations, homing, jogging), the arm's DH table and tool frame, the end-effector's M-code
// sequences with their timings, and the cameras (intrinsics or a calibration file, image size,
// mounting). Loading validates everything and fails with one line naming the file, the line and
// the field (missing, malformed, NaN, out of range), so nothing downstream sees a bad value.
//
// Frames and units are documented at the top of resources/rigs/pollinator.yaml: lengths in mm,
// angles in degrees, transforms named `b_from_a`, machine coordinates as GRBL reports them.
#pragma once

#include <array>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "calibration/base/expected.h"
#include "calibration/camera_model.h"
#include "calibration/rigid3.h"

namespace anthesis::robot {

enum class AxisUnits { kMillimetres, kDegrees };
const char* AxisUnitsName(AxisUnits units);  // "mm" or "deg"

enum class ControllerRole { kGantry, kArm };
const char* ControllerRoleName(ControllerRole role);  // "gantry" or "arm"

// Which GRBL 1.1 implementation the board runs; the protocol is the same, the limits differ.
enum class GrblFlavour { kGrbl, kGrblHal, kFluidNc };
const char* GrblFlavourName(GrblFlavour flavour);  // "grbl", "grblhal", "fluidnc"

// GRBL's axis order; an axis letter's index in it is its place in MPos/WPos/WCO reports.
inline constexpr const char* kGrblAxisOrder = "XYZABCUVW";
int GrblAxisIndex(char letter);  // -1 for a letter that is not an axis

struct AxisProfile {
  char letter = 'X';                          // G-code axis word: X Y Z A B C U V W
  AxisUnits units = AxisUnits::kMillimetres;  // mm for linear axes, deg for rotary joints
  double min = 0.0;                           // soft limits in machine coordinates, axis units
  double max = 0.0;
  double max_rate = 0.0;      // units/min (GRBL $110...)
  double acceleration = 0.0;  // units/s^2 (GRBL $120...)
  bool homing_positive = true;   // homing direction; false sets the axis bit of GRBL's $23
  double steps_per_unit = 80.0;  // GRBL $100...; used by the emulator and settings checks

  double travel() const { return max - min; }
  // Where GRBL puts the axis after homing: the switch end minus (plus) the pull-off.
  double HomePosition(double pulloff) const { return homing_positive ? max - pulloff : min + pulloff; }
};

struct HomingProfile {
  bool enabled = true;       // GRBL $22
  bool required = true;      // the client refuses every motion until homing succeeded
  double seek_rate = 1000.0;   // units/min ($25)
  double locate_rate = 100.0;  // units/min ($24)
  double pulloff = 1.0;        // units ($27)
  int debounce_ms = 100;       // ($26)
  double timeout_s = 120.0;    // longest a homing cycle may take before the client gives up
};

struct JogProfile {
  double max_rate = 1000.0;                          // units/min; every jog is capped to it
  std::vector<double> step_sizes = {0.1, 1.0, 10.0}; // step-jog increments offered to the user
  int heartbeat_timeout_ms = 150;  // a continuous jog stops when no heartbeat came for this long
};

struct ControllerProfile {
  std::string name;                          // key under `controllers:` ("gantry", "arm")
  ControllerRole role = ControllerRole::kGantry;
  std::string port = "sim";                  // serial device, or "sim" for the built-in emulator
  int baud = 115200;                         // any rate the OS accepts, non-standard included
  GrblFlavour flavour = GrblFlavour::kGrbl;
  int rx_buffer_bytes = 128;                 // controller's serial receive buffer
  double status_poll_hz = 10.0;              // `?` rate while connected
  double response_timeout_s = 5.0;           // longest wait for the `ok` of a non-motion line
  bool soft_limits = true;                   // GRBL $20
  bool hard_limits = true;                   // GRBL $21
  double junction_deviation_mm = 0.01;       // GRBL $11
  std::vector<AxisProfile> axes;             // declared axes, in GRBL order
  HomingProfile homing;
  JogProfile jog;

  bool IsSimulated() const { return port == "sim"; }
  const AxisProfile* FindAxis(char letter) const;
};

// One row of a standard (distal) DH table: T = Rz(theta + theta_offset) Tz(d) Tx(a) Rx(alpha).
struct DhJoint {
  std::string name;
  double a_mm = 0.0;
  double alpha_deg = 0.0;
  double d_mm = 0.0;
  double theta_offset_deg = 0.0;
  double min_deg = -180.0;  // joint limits (DH angle theta, before the offset is added)
  double max_deg = 180.0;
  double max_rate_deg_s = 60.0;
};

enum class IkKind { kUrAnalytic, kNumeric };

struct ArmProfile {
  std::string name;
  IkKind ik = IkKind::kUrAnalytic;   // `kinematics: ur` or `kinematics: dh`
  std::array<DhJoint, 6> joints;
  Rigid3 flange_from_tool;           // the tool (nozzle tip, +z = spray direction)
  std::array<double, 6> ready_joints_deg{};
  std::filesystem::path source;      // the file it was loaded from
};

// The arm as mounted on this rig, and how its joints map to controller axes.
struct ArmMount {
  ArmProfile arm;
  std::string controller;            // the controller driving the joints
  std::array<double, 6> axis_signs{1, 1, 1, 1, 1, 1};  // joint_deg = sign * axis + offset
  std::array<double, 6> axis_offsets_deg{};
  Rigid3 carriage_from_base;
};

struct EndEffectorProfile {
  std::string kind;        // "spray_nozzle" or "picking_head"
  std::string controller;  // the controller whose accessory outputs drive it
  std::map<std::string, double> parameters;                 // timings (s) and sizes (mm)
  std::map<std::string, std::vector<std::string>> actions;  // name -> line templates ({param})
  std::map<std::string, std::vector<std::string>> sequences;  // name -> action names
  Rigid3 carriage_from_tool;  // picking head's tool point on the Z slide (identity if absent)
};

enum class CameraMount { kCarriage, kGantry };
const char* CameraMountName(CameraMount mount);  // "carriage" or "gantry"

struct CameraProfile {
  std::string name;               // "main", "left", "right"
  std::string source = "sim";     // sim | /dev/videoN | video file | image folder
  int width = 640;                // image size in pixels
  int height = 480;
  std::optional<calibration::CameraModel> intrinsics;  // when given inline
  std::filesystem::path calibration_file;  // absolute; set when the profile names a file instead
  CameraMount mount = CameraMount::kCarriage;
  Rigid3 camera_from_mount;  // camera_from_carriage or camera_from_gantry
};

struct StereoProfile {
  std::string left;
  std::string right;
  double baseline_mm = 0.0;  // nominal; checked against the mountings when loading
};

struct PollinationProfile {
  double standoff_mm = 40.0;           // nozzle tip to pistil along the growth axis
  double approach_distance_mm = 80.0;  // straight approach starts this far beyond the standoff
  int approach_steps = 10;             // points checked for reachability along the approach
  double clearance_mm = 25.0;          // minimum distance from the nozzle line to other flowers
  double two_view_baseline_mm = 30.0;  // carriage move between the two views
};

struct PickingProfile {
  double approach_height_mm = 60.0;
  double lift_mm = 80.0;
  Eigen::Vector3d bin_position_mm = Eigen::Vector3d::Zero();  // machine coordinates
};

struct RigProfile {
  std::string name;
  std::string description;
  std::filesystem::path source;  // the file it was loaded from (empty when parsed from text)
  std::vector<ControllerProfile> controllers;
  std::optional<ArmMount> arm;
  std::optional<EndEffectorProfile> end_effector;
  std::vector<CameraProfile> cameras;
  std::optional<StereoProfile> stereo;
  std::optional<PollinationProfile> pollination;
  std::optional<PickingProfile> picking;

  const ControllerProfile* FindController(const std::string& name) const;
  const CameraProfile* FindCamera(const std::string& name) const;
  // For a stereo rig: right_camera_from_left_camera from the two mountings.
  Expected<Rigid3> RightFromLeft() const;
};

// Loads and validates a rig profile; the arm profile it names is loaded relative to it.
Expected<RigProfile> LoadRigProfile(const std::filesystem::path& path);
// The same from YAML text; relative paths inside resolve against base_dir.
Expected<RigProfile> ParseRigProfile(const std::string& yaml_text,
                                     const std::filesystem::path& base_dir,
                                     const std::string& source_name = "<text>");

Expected<ArmProfile> LoadArmProfile(const std::filesystem::path& path);
Expected<ArmProfile> ParseArmProfile(const std::string& yaml_text,
                                     const std::string& source_name = "<text>");

// The repository's resources/ folder ($ANTHESIS_RESOURCE_DIR overrides the built-in path).
std::filesystem::path ResourceDir();
// resources/rigs/<name>.yaml for a built-in name ("pollinator", "harvester"), else `name` itself.
std::filesystem::path RigProfilePath(const std::string& name_or_path);

}  // namespace anthesis::robot
