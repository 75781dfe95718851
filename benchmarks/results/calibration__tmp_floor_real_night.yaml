# Colour calibration for /work/main/missions/_tmp_floor_real.yaml, written by `mission calibrate` on 2026-12-13T23:03:23
# from a simulated lap (seed 101, light: night).
# Lap: 13 patches matched to the map; patch-middle frames read right: 100.0%, double-checks read right: 100.0%, labels agree with the simulator for 13/13 patches.
# Use it from the mission:
#   colours: {method: calibrated, file: /work/main/benchmarks/results/calibration__tmp_floor_real_night.yaml}
#   localization: {measurement_model: calibration, ...}
format: 1
created: '2026-12-13T23:03:23'
source: {kind: sim, mission: missions/_tmp_floor_real.yaml, seed: 101, lighting: night}
map: [green, orange, green, yellow, blue, green, orange, yellow, blue, blue, orange, yellow]
space: floor_line
floor: [90.35, 82.28, 68.17]
line: [40.07, 36.94, 31.28]
spread: 0.05
brightness: 0.06
gate: 5.0
margin: 1.5
read_share: 0.9166
classes:
  green:
    mean: [0.64517, 0.97002, 0.73081]
    cov:
    - [5.57917e-05, 7.96534e-05, 6.52808e-05]
    - [7.96534e-05, 0.000116471, 9.42886e-05]
    - [6.52808e-05, 9.42886e-05, 7.69668e-05]
    samples: 135
    patches: 4
  orange:
    mean: [1.30518, 0.68657, 0.43034]
    cov:
    - [4.85493e-06, 2.83238e-06, -3.39751e-06]
    - [2.83238e-06, 1.74623e-06, -1.55743e-06]
    - [-3.39751e-06, -1.55743e-06, 4.7175e-06]
    samples: 109
    patches: 3
  yellow:
    mean: [1.20219, 1.18978, 0.73788]
    cov:
    - [1.28176e-06, 1.94951e-06, -8.5617e-07]
    - [1.94951e-06, 3.18309e-06, -2.01065e-06]
    - [-8.5617e-07, -2.01065e-06, 3.00768e-06]
    samples: 107
    patches: 3
  blue:
    mean: [0.53801, 0.74142, 1.0634]
    cov:
    - [3.8757e-06, 4.93307e-06, 4.49635e-06]
    - [4.93307e-06, 6.37559e-06, 5.77215e-06]
    - [4.49635e-06, 5.77215e-06, 5.34526e-06]
    samples: 106
    patches: 3
measurement_model:
  green: {green: 0.942028, orange: 0.014493, yellow: 0.014493, blue: 0.014493, nothing: 0.014493}
  orange: {green: 0.017857, orange: 0.928572, yellow: 0.017857, blue: 0.017857, nothing: 0.017857}
  yellow: {green: 0.018519, orange: 0.018519, yellow: 0.925924, blue: 0.018519, nothing: 0.018519}
  blue: {green: 0.017857, orange: 0.017857, yellow: 0.017857, blue: 0.928572, nothing: 0.017857}
confusion_counts:
  green: {green: 64, orange: 0, yellow: 0, blue: 0, nothing: 0}
  orange: {green: 0, orange: 51, yellow: 0, blue: 0, nothing: 0}
  yellow: {green: 0, orange: 0, yellow: 49, blue: 0, nothing: 0}
  blue: {green: 0, orange: 0, yellow: 0, blue: 51, nothing: 0}
detection: {patches: 13, patches_entered: 13, frames_per_patch: 57.0, frames_to_enter: 4.0, wrong_colour_frames: 0, background_frames: 1044,
  background_read_as_colour: 0, patch_frames_read: 0.9166, recommended_enter_frames: 2, frames: 1787}
accuracy:
  frames_right: 1.0
  double_checks_right: 1.0
  labels_match_truth: 13/13
  per_colour:
    green: {patches: 4, frames: 135, frames_right: 1.0, double_checks: 64, double_checks_right: 1.0}
    orange: {patches: 3, frames: 109, frames_right: 1.0, double_checks: 51, double_checks_right: 1.0}
    yellow: {patches: 3, frames: 107, frames_right: 1.0, double_checks: 49, double_checks_right: 1.0}
    blue: {patches: 3, frames: 106, frames_right: 1.0, double_checks: 51, double_checks_right: 1.0}
lap:
  first_office: 0
  patches:
  - office: 0
    colour: green
    t_s: [1.03, 3.7]
    true_office: 0
  - office: 1
    colour: orange
    t_s: [10.0, 13.0]
    true_office: 1
  - office: 2
    colour: green
    t_s: [16.5, 19.13]
    true_office: 2
  - office: 3
    colour: yellow
    t_s: [22.2, 25.03]
    true_office: 3
  - office: 4
    colour: blue
    t_s: [31.7, 34.53]
    true_office: 4
  - office: 5
    colour: green
    t_s: [37.53, 40.23]
    true_office: 5
  - office: 6
    colour: orange
    t_s: [44.4, 47.33]
    true_office: 6
  - office: 7
    colour: yellow
    t_s: [51.8, 54.6]
    true_office: 7
  - office: 8
    colour: blue
    t_s: [59.03, 61.83]
    true_office: 8
  - office: 9
    colour: blue
    t_s: [65.93, 68.73]
    true_office: 9
  - office: 10
    colour: orange
    t_s: [72.83, 75.8]
    true_office: 10
  - office: 11
    colour: yellow
    t_s: [81.13, 84.0]
    true_office: 11
  - office: 0
    colour: green
    t_s: [86.6, 89.23]
    true_office: 0
notes: []
