# Colour calibration for /work/main/missions/_tmp_floor_real.yaml, written by `mission calibrate` on 2026-12-13T23:01:54
# from a simulated lap (seed 101, light: sunny).
# Lap: 13 patches matched to the map; patch-middle frames read right: 100.0%, double-checks read right: 100.0%, labels agree with the simulator for 13/13 patches.
# Use it from the mission:
#   colours: {method: calibrated, file: /work/main/benchmarks/results/calibration__tmp_floor_real_sunny.yaml}
#   localization: {measurement_model: calibration, ...}
format: 1
created: '2026-12-13T23:01:54'
source: {kind: sim, mission: missions/_tmp_floor_real.yaml, seed: 101, lighting: sunny}
map: [green, orange, green, yellow, blue, green, orange, yellow, blue, blue, orange, yellow]
space: floor_line
floor: [186.7, 176.71, 159.02]
line: [91.89, 87.55, 81.47]
spread: 0.05
gate: 5.0
margin: 1.5
read_share: 0.9182
classes:
  green:
    mean: [0.64465, 0.99665, 0.72856]
    cov:
    - [3.823e-05, 5.938e-05, 4.241e-05]
    - [5.938e-05, 9.27e-05, 6.581e-05]
    - [4.241e-05, 6.581e-05, 4.711e-05]
    samples: 134
    patches: 4
  orange:
    mean: [1.34857, 0.6926, 0.39198]
    cov:
    - [5.93e-06, 2.2e-06, -9.4e-07]
    - [2.2e-06, 1.97e-06, 1.38e-06]
    - [-9.4e-07, 1.38e-06, 2.78e-06]
    samples: 111
    patches: 3
  yellow:
    mean: [1.22322, 1.21496, 0.7069]
    cov:
    - [2.12e-06, 2.3e-06, 2.4e-07]
    - [2.3e-06, 2.53e-06, 8.0e-08]
    - [2.4e-07, 8.0e-08, 8.7e-07]
    samples: 108
    patches: 3
  blue:
    mean: [0.53647, 0.76107, 1.10843]
    cov:
    - [2.03e-06, 2.92e-06, 3.96e-06]
    - [2.92e-06, 4.34e-06, 6.01e-06]
    - [3.96e-06, 6.01e-06, 8.47e-06]
    samples: 105
    patches: 3
measurement_model:
  green: {green: 0.942856, orange: 0.014286, yellow: 0.014286, blue: 0.014286, nothing: 0.014286}
  orange: {green: 0.017857, orange: 0.928572, yellow: 0.017857, blue: 0.017857, nothing: 0.017857}
  yellow: {green: 0.018868, orange: 0.018868, yellow: 0.924528, blue: 0.018868, nothing: 0.018868}
  blue: {green: 0.017857, orange: 0.017857, yellow: 0.017857, blue: 0.928572, nothing: 0.017857}
confusion_counts:
  green: {green: 65, orange: 0, yellow: 0, blue: 0, nothing: 0}
  orange: {green: 0, orange: 51, yellow: 0, blue: 0, nothing: 0}
  yellow: {green: 0, orange: 0, yellow: 48, blue: 0, nothing: 0}
  blue: {green: 0, orange: 0, yellow: 0, blue: 51, nothing: 0}
detection: {patches: 13, patches_entered: 13, frames_per_patch: 57.0, frames_to_enter: 4.0, wrong_colour_frames: 0, background_frames: 1042,
  background_read_as_colour: 0, patch_frames_read: 0.9182, recommended_enter_frames: 2, frames: 1788}
accuracy:
  frames_right: 1.0
  double_checks_right: 1.0
  labels_match_truth: 13/13
  per_colour:
    green: {patches: 4, frames: 134, frames_right: 1.0, double_checks: 65, double_checks_right: 1.0}
    orange: {patches: 3, frames: 111, frames_right: 1.0, double_checks: 51, double_checks_right: 1.0}
    yellow: {patches: 3, frames: 108, frames_right: 1.0, double_checks: 48, double_checks_right: 1.0}
    blue: {patches: 3, frames: 105, frames_right: 1.0, double_checks: 51, double_checks_right: 1.0}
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
    t_s: [22.13, 25.0]
    true_office: 3
  - office: 4
    colour: blue
    t_s: [31.63, 34.43]
    true_office: 4
  - office: 5
    colour: green
    t_s: [37.43, 40.13]
    true_office: 5
  - office: 6
    colour: orange
    t_s: [44.23, 47.23]
    true_office: 6
  - office: 7
    colour: yellow
    t_s: [51.8, 54.63]
    true_office: 7
  - office: 8
    colour: blue
    t_s: [59.1, 61.9]
    true_office: 8
  - office: 9
    colour: blue
    t_s: [65.93, 68.73]
    true_office: 9
  - office: 10
    colour: orange
    t_s: [72.8, 75.8]
    true_office: 10
  - office: 11
    colour: yellow
    t_s: [81.13, 84.0]
    true_office: 11
  - office: 0
    colour: green
    t_s: [86.6, 89.3]
    true_office: 0
notes: []
