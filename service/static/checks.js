// The checks by kind (words, unit, severity, family...), for the page's tables
// and charts. Generated from pkmcheck.checks by scripts/gen_checks.py: do not edit.
"use strict";
const CHECKS = Object.freeze({
  "unreachable": {"label": "the legs reach the point in their working modes", "unit": "mm", "severity": "error", "family": "path", "leaves": "table", "words": "a leg cannot reach the path"},
  "joint_limit": {"label": "joints within the joint limits (the useful zone)", "unit": "mm", "severity": "error", "family": "path", "leaves": "table", "words": "an actuator runs past its travel"},
  "lambda_min": {"label": "lambda_1 above lambda_min", "unit": "", "severity": "error", "family": "path", "leaves": "table", "words": "the table moves too slowly for its actuators (λ₁ too small)"},
  "lambda_max": {"label": "lambda_2 below lambda_max", "unit": "", "severity": "error", "family": "path", "leaves": "table", "words": "the actuators amplify speed too much (λ₂ too large)"},
  "parallel_singularity": {"label": "no parallel singularity, tau kept", "unit": "", "severity": "error", "family": "path", "leaves": "table", "words": "the legs line up (a singular posture)"},
  "serial_singularity": {"label": "no serial singularity", "unit": "", "severity": "error", "family": "path", "leaves": "table", "words": "a leg stands square to its rail (a singular posture)"},
  "z_limit": {"label": "Z within its travel", "unit": "mm", "severity": "error", "family": "path", "leaves": "z_travel", "words": "Z leaves its travel"},
  "joint_speed": {"label": "joint speeds at the programmed feed", "unit": "mm/min", "severity": "warning", "family": "path", "leaves": null, "words": "the actuators cannot hold the programmed feed"},
  "joint_velocity": {"label": "joint velocities under LinuxCNC's planner within [JOINT_n]MAX_VELOCITY", "unit": "mm/s", "severity": "warning", "family": "timed", "leaves": null, "words": "the actuators run faster than their drives allow", "peaks": "peak_velocity", "limits": "joint_max_velocity"},
  "joint_acceleration": {"label": "joint accelerations under LinuxCNC's planner within [JOINT_n]MAX_ACCELERATION", "unit": "mm/s²", "severity": "warning", "family": "timed", "leaves": null, "words": "the actuators accelerate harder than their drives allow", "peaks": "peak_acceleration", "limits": "joint_max_acceleration"},
});
