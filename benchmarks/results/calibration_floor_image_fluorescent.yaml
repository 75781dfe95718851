# Colour calibration for /work/main/missions/lab_calibrated.yaml, written by `mission calibrate` on 2026-12-14T02:02:45
# from a simulated lap (seed 101, light: fluorescent).
# Lap: 13 patches matched to the map; patch-middle frames read right: 100.0%, double-checks read right: 100.0%, labels agree with the simulator for 13/13 patches.
# Use it from the mission:
#   colours: {method: calibrated, file: /work/main/benchmarks/results/calibration_floor_image_fluorescent.yaml}
#   localization: {measurement_model: calibration, ...}
format: 1
created: '2026-12-14T02:02:45'
source: {kind: sim, mission: floor image, seed: 101, lighting: fluorescent}
map: [green, orange, green, yellow, blue, green, orange, yellow, blue, blue, orange, yellow]
space: floor_line
floor: [145.33, 151.95, 133.09]
line: [66.76, 70.28, 63.49]
spread: 0.05
brightness: 0.06
gate: 5.0
margin: 1.5
read_share: 0.9129
classes:
  green:
    mean: [0.62384, 0.98672, 0.7076]
    cov:
    - [0.00527051, 0.00643957, 0.00546556]
    - [0.00643957, 0.00787234, 0.00667883]
    - [0.00546556, 0.00667883, 0.00566838]
    samples: 134
    patches: 4
  orange:
    mean: [1.36718, 0.68004, 0.36286]
    cov:
    - [0.0111356, 0.00771935, 0.0063818]
    - [0.00771935, 0.00535314, 0.00442809]
    - [0.0063818, 0.00442809, 0.00366625]
    samples: 111
    patches: 3
  yellow:
    mean: [1.21918, 1.21152, 0.67775]
    cov:
    - [0.0100845, 0.00991377, 0.0076909]
    - [0.00991377, 0.009746, 0.00756011]
    - [0.0076909, 0.00756011, 0.00587024]
    samples: 108
    patches: 3
  blue:
    mean: [0.52441, 0.75927, 1.12522]
    cov:
    - [0.00446817, 0.00514913, 0.00640054]
    - [0.00514913, 0.00593391, 0.00737608]
    - [0.00640054, 0.00737608, 0.00916907]
    samples: 105
    patches: 3
measurement_model:
  green: {green: 0.942856, orange: 0.014286, yellow: 0.014286, blue: 0.014286, nothing: 0.014286}
  orange: {green: 0.017857, orange: 0.928572, yellow: 0.017857, blue: 0.017857, nothing: 0.017857}
  yellow: {green: 0.018868, orange: 0.018868, yellow: 0.924528, blue: 0.018868, nothing: 0.018868}
  blue: {green: 0.018182, orange: 0.018182, yellow: 0.018182, blue: 0.927272, nothing: 0.018182}
confusion_counts:
  green: {green: 65, orange: 0, yellow: 0, blue: 0, nothing: 0}
  orange: {green: 0, orange: 51, yellow: 0, blue: 0, nothing: 0}
  yellow: {green: 0, orange: 0, yellow: 48, blue: 0, nothing: 0}
  blue: {green: 0, orange: 0, yellow: 0, blue: 50, nothing: 0}
detection: {patches: 13, patches_entered: 13, frames_per_patch: 57.0, frames_to_enter: 4.0, wrong_colour_frames: 0, background_frames: 1038,
  background_read_as_colour: 0, patch_frames_read: 0.9129, recommended_enter_frames: 2, frames: 1784}
accuracy:
  frames_right: 1.0
  double_checks_right: 1.0
  labels_match_truth: 13/13
  per_colour:
    green: {patches: 4, frames: 134, frames_right: 1.0, double_checks: 65, double_checks_right: 1.0}
    orange: {patches: 3, frames: 111, frames_right: 1.0, double_checks: 51, double_checks_right: 1.0}
    yellow: {patches: 3, frames: 108, frames_right: 1.0, double_checks: 48, double_checks_right: 1.0}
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
    t_s: [31.53, 34.4]
    true_office: 4
  - office: 5
    colour: green
    t_s: [37.4, 40.1]
    true_office: 5
  - office: 6
    colour: orange
    t_s: [44.2, 47.2]
    true_office: 6
  - office: 7
    colour: yellow
    t_s: [51.7, 54.5]
    true_office: 7
  - office: 8
    colour: blue
    t_s: [58.9, 61.7]
    true_office: 8
  - office: 9
    colour: blue
    t_s: [65.8, 68.53]
    true_office: 9
  - office: 10
    colour: orange
    t_s: [72.6, 75.6]
    true_office: 10
  - office: 11
    colour: yellow
    t_s: [80.9, 83.8]
    true_office: 11
  - office: 0
    colour: green
    t_s: [86.4, 89.1]
    true_office: 0
notes: []
