# Colour calibration for /work/main/missions/lab_calibrated.yaml, written by `mission calibrate` on 2026-12-13T23:39:29
# from a simulated lap (seed 101, light: fluorescent).
# Lap: 13 patches matched to the map; patch-middle frames read right: 100.0%, double-checks read right: 100.0%, labels agree with the simulator for 13/13 patches.
# Use it from the mission:
#   colours: {method: calibrated, file: /work/main/benchmarks/results/calibration_floor_image_fluorescent.yaml}
#   localization: {measurement_model: calibration, ...}
format: 1
created: '2026-12-13T23:39:29'
source: {kind: sim, mission: floor image, seed: 101, lighting: fluorescent}
map: [green, orange, green, yellow, blue, green, orange, yellow, blue, blue, orange, yellow]
space: floor_line
floor: [145.29, 152.0, 133.02]
line: [66.73, 70.23, 63.53]
spread: 0.05
brightness: 0.06
gate: 5.0
margin: 1.5
read_share: 0.9104
classes:
  green:
    mean: [0.62694, 0.99113, 0.71104]
    cov:
    - [0.00532853, 0.00650872, 0.00552678]
    - [0.00650872, 0.00795265, 0.00675092]
    - [0.00552678, 0.00675092, 0.00573277]
    samples: 136
    patches: 4
  orange:
    mean: [1.36507, 0.67887, 0.36142]
    cov:
    - [0.0111289, 0.00771221, 0.00638499]
    - [0.00771221, 0.00534699, 0.0044299]
    - [0.00638499, 0.0044299, 0.00367454]
    samples: 111
    patches: 3
  yellow:
    mean: [1.21934, 1.2118, 0.67772]
    cov:
    - [0.0100499, 0.00988793, 0.00768017]
    - [0.00988793, 0.00972869, 0.00755599]
    - [0.00768017, 0.00755599, 0.0058713]
    samples: 108
    patches: 3
  blue:
    mean: [0.52488, 0.7603, 1.12706]
    cov:
    - [0.00446104, 0.00513922, 0.0064027]
    - [0.00513922, 0.00592091, 0.00737635]
    - [0.0064027, 0.00737635, 0.00918987]
    samples: 107
    patches: 3
measurement_model:
  green: {green: 0.942028, orange: 0.014493, yellow: 0.014493, blue: 0.014493, nothing: 0.014493}
  orange: {green: 0.018182, orange: 0.927272, yellow: 0.018182, blue: 0.018182, nothing: 0.018182}
  yellow: {green: 0.018868, orange: 0.018868, yellow: 0.924528, blue: 0.018868, nothing: 0.018868}
  blue: {green: 0.017857, orange: 0.017857, yellow: 0.017857, blue: 0.928572, nothing: 0.017857}
confusion_counts:
  green: {green: 64, orange: 0, yellow: 0, blue: 0, nothing: 0}
  orange: {green: 0, orange: 50, yellow: 0, blue: 0, nothing: 0}
  yellow: {green: 0, orange: 0, yellow: 48, blue: 0, nothing: 0}
  blue: {green: 0, orange: 0, yellow: 0, blue: 51, nothing: 0}
detection: {patches: 13, patches_entered: 13, frames_per_patch: 58.0, frames_to_enter: 4.0, wrong_colour_frames: 0, background_frames: 1037,
  background_read_as_colour: 0, patch_frames_read: 0.9104, recommended_enter_frames: 2, frames: 1785}
accuracy:
  frames_right: 1.0
  double_checks_right: 1.0
  labels_match_truth: 13/13
  per_colour:
    green: {patches: 4, frames: 136, frames_right: 1.0, double_checks: 64, double_checks_right: 1.0}
    orange: {patches: 3, frames: 111, frames_right: 1.0, double_checks: 50, double_checks_right: 1.0}
    yellow: {patches: 3, frames: 108, frames_right: 1.0, double_checks: 48, double_checks_right: 1.0}
    blue: {patches: 3, frames: 107, frames_right: 1.0, double_checks: 51, double_checks_right: 1.0}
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
    t_s: [22.1, 24.93]
    true_office: 3
  - office: 4
    colour: blue
    t_s: [31.6, 34.43]
    true_office: 4
  - office: 5
    colour: green
    t_s: [37.4, 40.13]
    true_office: 5
  - office: 6
    colour: orange
    t_s: [44.2, 47.23]
    true_office: 6
  - office: 7
    colour: yellow
    t_s: [51.7, 54.53]
    true_office: 7
  - office: 8
    colour: blue
    t_s: [59.0, 61.83]
    true_office: 8
  - office: 9
    colour: blue
    t_s: [65.9, 68.7]
    true_office: 9
  - office: 10
    colour: orange
    t_s: [72.8, 75.73]
    true_office: 10
  - office: 11
    colour: yellow
    t_s: [81.03, 83.9]
    true_office: 11
  - office: 0
    colour: green
    t_s: [86.5, 89.13]
    true_office: 0
notes: []
