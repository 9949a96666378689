# S3 with a 316 stainless-steel drill pipe instead of the 6061-T6 aluminium one: the drill-string
# limits in the loop (thesis §3.3–3.4; SPEC §11). The thesis chose aluminium because a steel pipe
# of the same size (OD 3/8 in, wall 0.049 in) stays elastic only down to a radius of curvature of
# 4.86 m (§3.4.3; handbook E 193 GPa, σ_ys 205 MPa give 4.48 m), about 1 in of horizontal
# displacement, while S3 needs 8.07 in. Bent that far, the bending stress eats the pipe's yield
# strength and its twist-off torque (eq. 3.13–3.19, at the design 100 bar and 500 N) falls
# towards zero — below even the 0.21 N·m the bit takes at 30 N WOB (Table 3.2).
# Noise as s3-competition-noisy. min_radius_m is the thesis's 4.86 m for steel.
# Expect: the path warnings say the reference path and the BHA (43.4 °/m, radius 1.32 m) bend
# the pipe below 4.86 m; the supervisor trips on "TD torque … above twist-off limit … at … in
# displacement" once the estimated bit is about 2 in out, re-drills into the same limit, and
# after max_safety_sequences (2) the run ends ABORTED with that reason (not FINISHED).
name: s3-twist-off
description: S3 with a 316 steel drill pipe; the torque trips the twist-off limit.
seed: 1
targets:
  - [0.0, 0.0, 0.2]
  - [0.07, 0.0, 0.5]
  - [0.20, 0.05, 0.8]
noise:
  acc_bias: 0.05
  acc_noise: 0.01
  mag_bias: 0.05
  mag_noise: 0.01
  w_omega: 1.0e-8
  w_pos: 1.0e-8
controller:
  kind: pid
operation:
  survey_interval_m: null  # the thesis's operation: no survey stops
  max_safety_sequences: 2
drillstring:
  material: "316"
  min_radius_m: 4.86
