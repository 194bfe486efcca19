# The pollinating rig (paper C): a carriage that moves along the plant row (the gantry's X),
# a camera on the carriage, and a 6R arm on the carriage carrying a pollen spray nozzle.
#
# Frames (all lengths in mm, angles in degrees):
#   gantry    fixed to the rails; axes along the machine's X, Y, Z; origin at machine zero.
#   carriage  moves with the gantry: gantry_from_carriage is the translation by the machine
#             position (MPos) of the declared axes.
#   camera    OpenCV convention: x right, y down, z forward (the optical axis).
#   arm base  the arm's DH base frame (z up), see resources/arms/.
# Transforms are named `b_from_a` (maps points in a to points in b). Each is given by a
# translation and exactly one of rotation_rpy_deg [roll, pitch, yaw] (R = Rz(yaw) Ry(pitch)
# Rx(roll)), rotation_quat_wxyz [w, x, y, z] or rotation_matrix (3 rows of 3).
#
# Machine coordinates follow GRBL's convention: after homing towards +X the machine position is
# -pulloff, and the travel is [-max_travel, 0]. Soft limits below are in machine coordinates.

name: pollinator
description: Cantaloupe pollination carriage with a 6R spray arm (paper C)

controllers:
  gantry:
    role: gantry
    port: sim            # a device (/dev/ttyUSB0) or "sim" for the built-in GRBL emulator
    baud: 115200
    flavour: grbl        # grbl (1.1, 128-byte RX buffer) | grblhal | fluidnc
    rx_buffer_bytes: 128
    status_poll_hz: 10
    response_timeout_s: 5.0     # longest wait for the `ok` of a line that does not move
    soft_limits: true
    hard_limits: true
    junction_deviation_mm: 0.010
    axes:
      - {letter: X, units: mm, min: -3000.0, max: 0.0, max_rate: 6000.0, acceleration: 300.0, homing_direction: positive, steps_per_unit: 80.0}
    homing:
      enabled: true
      required: true     # refuse every motion until a homing cycle has succeeded
      seek_rate: 3000.0  # units/min ($25)
      locate_rate: 200.0 # units/min ($24)
      pulloff: 2.0       # units ($27)
      debounce_ms: 100   # ($26)
      timeout_s: 120.0
    jog:
      max_rate: 3000.0         # units/min
      step_sizes: [0.1, 1.0, 10.0, 100.0]
      heartbeat_timeout_ms: 150  # continuous jog stops when the GUI stops confirming
  arm:
    role: arm
    port: sim
    baud: 115200
    flavour: grblhal     # six axes need grblHAL (GRBL 1.1 on an AVR has only XYZ)
    rx_buffer_bytes: 1024
    status_poll_hz: 10
    response_timeout_s: 5.0
    soft_limits: true
    hard_limits: true
    junction_deviation_mm: 0.010
    # Joint axes in degrees; min/max come from the arm profile's joint limits when omitted.
    axes:
      - {letter: X, units: deg, max_rate: 3600.0, acceleration: 240.0, homing_direction: positive, steps_per_unit: 100.0}
      - {letter: Y, units: deg, max_rate: 3600.0, acceleration: 240.0, homing_direction: positive, steps_per_unit: 100.0}
      - {letter: Z, units: deg, max_rate: 3600.0, acceleration: 240.0, homing_direction: positive, steps_per_unit: 100.0}
      - {letter: A, units: deg, max_rate: 5400.0, acceleration: 360.0, homing_direction: positive, steps_per_unit: 100.0}
      - {letter: B, units: deg, max_rate: 5400.0, acceleration: 360.0, homing_direction: positive, steps_per_unit: 100.0}
      - {letter: C, units: deg, max_rate: 5400.0, acceleration: 360.0, homing_direction: positive, steps_per_unit: 100.0}
    homing:
      enabled: true
      required: true
      seek_rate: 1800.0
      locate_rate: 120.0
      pulloff: 2.0
      debounce_ms: 100
      timeout_s: 180.0
    jog:
      max_rate: 1200.0
      step_sizes: [0.1, 1.0, 5.0, 15.0]
      heartbeat_timeout_ms: 150

arm:
  profile: ../arms/ur5e.yaml
  controller: arm
  # Joint i (radians in the DH table) = sign * axis value + offset.
  axis_signs: [1, 1, 1, 1, 1, 1]
  axis_offsets_deg: [0, 0, 0, 0, 0, 0]
  carriage_from_base:
    translation_mm: [200.0, 120.0, 300.0]
    rotation_rpy_deg: [0.0, 0.0, 90.0]

end_effector:
  kind: spray_nozzle
  controller: arm
  parameters:
    pulse_s: 0.25        # one pollen puff
    valve_settle_s: 0.05 # valve opening delay before the pulse counts
  # Each action is a list of lines sent in order; {name} is replaced by the parameter's value.
  # Only accessory M-codes (M3/M4/M5 with S, M7/M8/M9, M62-M65 on grblHAL) and G4 dwells.
  actions:
    valve_on:  ["M8", "G4 P{valve_settle_s}"]
    valve_off: ["M9"]
    spray_pulse: ["M8", "G4 P{pulse_s}", "M9"]

cameras:
  - name: main
    source: sim          # sim | /dev/videoN | a video file | an image folder
    width: 640
    height: 480
    # Paper C's calibrated camera (its Table 1); replace with `calibration_file: path` (relative
    # to this file) once the station has calibrated the real one.
    intrinsics:
      fx: 833.42
      fy: 833.73
      cx: 316.25
      cy: 241.62
      lens: pinhole5
      distortion: [0.01436, -0.17403, -0.08447, -0.06694, 0.12799]
    # Looking across the row (+Y), image x along the carriage's travel (+X), image y down.
    carriage_from_camera:
      translation_mm: [0.0, 50.0, 600.0]
      rotation_matrix: [[1, 0, 0], [0, 0, 1], [0, -1, 0]]

pollination:
  standoff_mm: 40.0          # nozzle tip to pistil, along the flower's growth axis
  approach_distance_mm: 80.0 # straight-line approach starts this far beyond the standoff
  approach_steps: 10         # reachability is checked at this many points along the line
  clearance_mm: 25.0         # minimum distance from the nozzle line to any other flower
  two_view_baseline_mm: 30.0 # carriage move between view i and view i+1
