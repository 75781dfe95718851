# Colour calibration for /work/main/missions/_tmp_lab_real.yaml, written by `mission calibrate` on 2026-12-13T23:04:05
# from a simulated lap (seed 101, light: night).
# Lap: 13 patches matched to the map; patch-middle frames read right: 100.0%, double-checks read right: 100.0%, labels agree with the simulator for 13/13 patches.
# Use it from the mission:
#   colours: {method: calibrated, file: /work/main/benchmarks/results/calibration__tmp_lab_real_night.yaml}
#   localization: {measurement_model: calibration, ...}
format: 1
created: '2026-12-13T23:04:05'
source: {kind: sim, mission: missions/_tmp_lab_real.yaml, seed: 101, lighting: night}
map: [green, orange, green, yellow, blue, green, orange, yellow, blue, blue, orange, yellow]
space: floor_line
floor: [90.49, 82.42, 68.32]
line: [40.85, 37.01, 32.0]
spread: 0.05
brightness: 0.06
gate: 5.0
margin: 1.5
read_share: 0.9246
classes:
  green:
    mean: [0.64061, 0.9713, 0.72524]
    cov:
    - [6.94644e-07, -7.60557e-07, -2.6548e-07]
    - [-7.60557e-07, 1.08342e-06, 4.73089e-07]
    - [-2.6548e-07, 4.73089e-07, 4.31013e-07]
    samples: 133
    patches: 4
  orange:
    mean: [1.30225, 0.68236, 0.4172]
    cov:
    - [9.34045e-06, 1.66677e-06, 5.07646e-07]
    - [1.66677e-06, 5.03687e-07, 2.52786e-07]
    - [5.07646e-07, 2.52786e-07, 2.75504e-07]
    samples: 107
    patches: 3
  yellow:
    mean: [1.20148, 1.18671, 0.73163]
    cov:
    - [8.5626e-07, 1.2354e-06, 1.1375e-06]
    - [1.2354e-06, 1.9261e-06, 1.64492e-06]
    - [1.1375e-06, 1.64492e-06, 1.628e-06]
    samples: 102
    patches: 3
  blue:
    mean: [0.52681, 0.73549, 1.05678]
    cov:
    - [7.65477e-07, -1.18585e-06, -2.32612e-06]
    - [-1.18585e-06, 3.8844e-06, 6.11859e-06]
    - [-2.32612e-06, 6.11859e-06, 1.02482e-05]
    samples: 105
    patches: 3
measurement_model:
  green: {green: 0.942028, orange: 0.014493, yellow: 0.014493, blue: 0.014493, nothing: 0.014493}
  orange: {green: 0.018868, orange: 0.924528, yellow: 0.018868, blue: 0.018868, nothing: 0.018868}
  yellow: {green: 0.018868, orange: 0.018868, yellow: 0.924528, blue: 0.018868, nothing: 0.018868}
  blue: {green: 0.018182, orange: 0.018182, yellow: 0.018182, blue: 0.927272, nothing: 0.018182}
confusion_counts:
  green: {green: 64, orange: 0, yellow: 0, blue: 0, nothing: 0}
  orange: {green: 0, orange: 48, yellow: 0, blue: 0, nothing: 0}
  yellow: {green: 0, orange: 0, yellow: 48, blue: 0, nothing: 0}
  blue: {green: 0, orange: 0, yellow: 0, blue: 50, nothing: 0}
detection: {patches: 13, patches_entered: 13, frames_per_patch: 57.0, frames_to_enter: 4.0, wrong_colour_frames: 0, background_frames: 1190,
  background_read_as_colour: 0, patch_frames_read: 0.9246, recommended_enter_frames: 2, frames: 1919}
accuracy:
  frames_right: 1.0
  double_checks_right: 1.0
  labels_match_truth: 13/13
  per_colour:
    green: {patches: 4, frames: 133, frames_right: 1.0, double_checks: 64, double_checks_right: 1.0}
    orange: {patches: 3, frames: 107, frames_right: 1.0, double_checks: 48, double_checks_right: 1.0}
    yellow: {patches: 3, frames: 102, frames_right: 1.0, double_checks: 48, double_checks_right: 1.0}
    blue: {patches: 3, frames: 105, frames_right: 1.0, double_checks: 50, double_checks_right: 1.0}
lap:
  first_office: 0
  patches:
  - office: 0
    colour: green
    t_s: [1.03, 3.7]
    true_office: 0
  - office: 1
    colour: orange
    t_s: [5.83, 8.7]
    true_office: 1
  - office: 2
    colour: green
    t_s: [10.8, 13.5]
    true_office: 2
  - office: 3
    colour: yellow
    t_s: [15.7, 18.43]
    true_office: 3
  - office: 4
    colour: blue
    t_s: [28.93, 31.73]
    true_office: 4
  - office: 5
    colour: green
    t_s: [33.83, 36.53]
    true_office: 5
  - office: 6
    colour: orange
    t_s: [47.1, 49.93]
    true_office: 6
  - office: 7
    colour: yellow
    t_s: [52.0, 54.7]
    true_office: 7
  - office: 8
    colour: blue
    t_s: [56.8, 59.6]
    true_office: 8
  - office: 9
    colour: blue
    t_s: [61.7, 64.5]
    true_office: 9
  - office: 10
    colour: orange
    t_s: [75.0, 77.8]
    true_office: 10
  - office: 11
    colour: yellow
    t_s: [79.9, 82.7]
    true_office: 11
  - office: 0
    colour: green
    t_s: [93.23, 95.83]
    true_office: 0
notes: []
