// The checks' labels, units and severities by kind, for the page's tables.
// Generated from pkmcheck.checks by scripts/gen_checks.py: do not edit.
"use strict";
const CHECKS = Object.freeze({
  "unreachable": {"label": "the legs reach the point in their working modes", "unit": "mm", "severity": "error"},
  "joint_limit": {"label": "joints within the joint limits (the useful zone)", "unit": "mm", "severity": "error"},
  "lambda_min": {"label": "lambda_1 above lambda_min", "unit": "", "severity": "error"},
  "lambda_max": {"label": "lambda_2 below lambda_max", "unit": "", "severity": "error"},
  "parallel_singularity": {"label": "no parallel singularity, tau kept", "unit": "", "severity": "error"},
  "serial_singularity": {"label": "no serial singularity", "unit": "", "severity": "error"},
  "z_limit": {"label": "Z within its travel", "unit": "mm", "severity": "error"},
  "joint_speed": {"label": "joint speeds at the programmed feed", "unit": "mm/min", "severity": "warning"},
});
