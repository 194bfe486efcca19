# A 3-axis Cartesian gantry (the harvester's) with one camera on the Z slide looking down beside
# the picking head: the camera-to-rig step's touch-off case (tests/gui/camera_to_rig_test.cc).
# The camera moves with the carriage and sees a board fixed on the bed; the picking head's tool
# point (carriage_from_tool) is what touches the board's origin corner off.
#
# Frames: as resources/rigs/harvester.yaml (gantry fixed, carriage = translation by MPos,
# camera in OpenCV convention).

name: carriage_camera
description: 3-axis gantry with a downward camera on the carriage (touch-off test rig)

controllers:
  gantry:
    role: gantry
    port: sim
    baud: 115200
    flavour: grbl
    rx_buffer_bytes: 128
    status_poll_hz: 10
    response_timeout_s: 5.0
    soft_limits: true
    hard_limits: true
    junction_deviation_mm: 0.010
    axes:
      - {letter: X, units: mm, min: -1200.0, max: 0.0, max_rate: 5000.0, acceleration: 250.0, homing_direction: positive, steps_per_unit: 80.0}
      - {letter: Y, units: mm, min: -800.0,  max: 0.0, max_rate: 5000.0, acceleration: 250.0, homing_direction: positive, steps_per_unit: 80.0}
      - {letter: Z, units: mm, min: -350.0,  max: 0.0, max_rate: 2000.0, acceleration: 150.0, homing_direction: positive, steps_per_unit: 400.0}
    homing:
      enabled: true
      required: true
      seek_rate: 2000.0
      locate_rate: 150.0
      pulloff: 2.0
      debounce_ms: 100
      timeout_s: 120.0
    jog:
      max_rate: 2500.0
      step_sizes: [0.1, 1.0, 10.0, 100.0]
      heartbeat_timeout_ms: 150

# The picking head is driven by the gantry controller's accessory outputs:
#   claws (pneumatic gripper valve)  spindle enable: M3 S1000 closes, M5 opens
#   suction nozzle                   mist coolant M7
#   air cylinder (pushes the nozzle) flood coolant M8
# GRBL's M9 switches both coolant outputs off: releasing suction also retracts the cylinder.
# M7 needs a GRBL built with ENABLE_M7 (its `$I` answer shows `M` in [OPT:...]).
end_effector:
  kind: picking_head
  controller: gantry
  parameters:
    claw_s: 0.40       # pneumatic claws travel time
    cylinder_s: 0.30   # air cylinder stroke time
    suction_s: 0.50    # suction build-up on the stamen
    claw_spacing_mm: 30.0
  # The claws' centre (between the two globoid claws, at their tips) on the Z slide.
  carriage_from_tool:
    translation_mm: [0.0, 0.0, -180.0]
    rotation_rpy_deg: [0.0, 0.0, 0.0]
  actions:
    claws_close:      ["M3 S1000", "G4 P{claw_s}"]
    claws_open:       ["M5", "G4 P{claw_s}"]
    cylinder_extend:  ["M8", "G4 P{cylinder_s}"]
    suction_on:       ["M7", "G4 P{suction_s}"]
    suction_off:      ["M9", "G4 P{cylinder_s}"]    # also retracts the cylinder (M9 clears M7 and M8)
    cylinder_retract: ["M9", "G4 P{cylinder_s}"]    # also stops suction
  # The picking cycle of paper H, section 2.1: close, open, suck the stamen, grip, (lift),
  # release into the bin. Motions between steps are planned by the mission.
  sequences:
    grip: [claws_close, claws_open, cylinder_extend, suction_on, claws_close]
    release: [claws_open, suction_off]

cameras:
  - name: top
    source: sim
    width: 640
    height: 480
    intrinsics: {fx: 640.0, fy: 640.0, cx: 319.5, cy: 239.5, lens: pinhole5, distortion: [0, 0, 0, 0, 0]}
    # Beside the picking head, 250 mm above the carriage origin, looking straight down with a
    # slight roll: image x along +X, image y along -Y.
    carriage_from_camera:
      translation_mm: [-70.0, 45.0, 250.0]
      rotation_rpy_deg: [180.0, 0.0, 3.0]

picking:
  approach_height_mm: 60.0
  lift_mm: 80.0
  bin_position_mm: [-50.0, -50.0, -20.0]
