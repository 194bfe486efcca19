# A UR5e-like 6R arm: the default arm of the pollinating rig (paper C).
#
# Kinematics: standard (distal) Denavit-Hartenberg parameters, one row per joint, in the
# order base -> flange. For joint i: T(i-1 -> i) = Rz(theta_i + theta_offset) Tz(d) Tx(a) Rx(alpha).
# Lengths in mm, angles in degrees. These are Universal Robots' published UR5e values, so the
# analytic IK for UR-type wrists (three parallel middle axes, a spherical-offset wrist) applies.
#
# Frames: `base` (z up, on the arm's mounting flange on the carriage), `flange` (the tool
# flange after joint 6), `tool` (the spray nozzle's tip; its +z is the spray direction).
#
# Joint limits are what the controller's soft limits allow for this rig (narrower than the real
# UR5e's +-360 deg on purpose: the shoulder stays above the base plane, the elbow never folds
# back on itself). Axis letters map controller axes to joints 1..6.

name: ur5e-like
kinematics: ur   # ur: analytic IK for UR-type wrists; dh: damped least-squares numeric IK
dh_convention: standard
joints:
  - {name: shoulder_pan,  a: 0.0,     alpha: 90.0,  d: 162.5, theta_offset: 0.0, min: -270.0, max: 270.0, max_rate_deg_s: 60.0}
  - {name: shoulder_lift, a: -425.0,  alpha: 0.0,   d: 0.0,   theta_offset: 0.0, min: -180.0, max: 0.0,   max_rate_deg_s: 60.0}
  - {name: elbow,         a: -392.2,  alpha: 0.0,   d: 0.0,   theta_offset: 0.0, min: -165.0, max: 165.0, max_rate_deg_s: 60.0}
  - {name: wrist_1,       a: 0.0,     alpha: 90.0,  d: 133.3, theta_offset: 0.0, min: -270.0, max: 270.0, max_rate_deg_s: 90.0}
  - {name: wrist_2,       a: 0.0,     alpha: -90.0, d: 99.7,  theta_offset: 0.0, min: -270.0, max: 270.0, max_rate_deg_s: 90.0}
  - {name: wrist_3,       a: 0.0,     alpha: 0.0,   d: 99.6,  theta_offset: 0.0, min: -360.0, max: 360.0, max_rate_deg_s: 90.0}

# The spray nozzle: 120 mm straight out of the flange along its z axis.
flange_from_tool:
  translation_mm: [0.0, 0.0, 120.0]
  rotation_rpy_deg: [0.0, 0.0, 0.0]

# A folded pose above the base, out of the plants' way; missions start and end here.
ready_joints_deg: [0.0, -90.0, 90.0, -90.0, -90.0, 0.0]
