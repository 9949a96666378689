# S3 "competition-realistic" with full noise and bias (thesis §8.4.2, SPEC §12): accelerometer and
# magnetometer bias 0.05, noise 0.01, process noise 1e-8 on Euler and position rates.
# Controller: NMPC (multiple shooting, Gauss-Newton SQP, 2 iterations a step, warm-started); reference: cubic spline through the targets.
# One of the six combinations of the thesis's results table; the thesis scored
# 0.0557 m (real) / 0.0492 m (estimated) for this combination.
# Expect: finishes; see benchmarks/bench_thesis_table.py for the median and spread over seeds.
name: s3-noisy-nmpc-spline
description: Thesis case S3 with full noise and bias, NMPC + spline path (thesis 0.0557 / 0.0492 m).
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
path:
  method: spline
controller:
  kind: nmpc
operation:
  survey_interval_m: null  # the thesis's operation: no survey stops
