# Colour calibration for /work/main/missions/_tmp_floor_real.yaml, written by `mission calibrate` on 2026-12-13T22:53:11
# from a simulated lap (seed 101, light: fluorescent).
# Lap: 13 patches matched to the map; patch-middle frames read right: 100.0%, double-checks read right: 100.0%, labels agree with the simulator for 13/13 patches.
# Use it from the mission:
#   colours: {method: calibrated, file: /work/main/benchmarks/results/calibration__tmp_floor_real_fluorescent.yaml}
#   localization: {measurement_model: calibration, ...}
format: 1
created: '2026-12-13T22:53:11'
source: {kind: sim, mission: missions/_tmp_floor_real.yaml, seed: 101, lighting: fluorescent}
map: [green, orange, green, yellow, blue, green, orange, yellow, blue, blue, orange, yellow]
space: floor_line
floor: [145.47, 152.15, 133.12]
line: [84.83, 88.66, 79.02]
spread: 0.04
gate: 4.0
margin: 1.5
read_share: 0.9022
classes:
  green:
    mean: [0.51877, 0.98063, 0.62606]
    cov:
    - [0.01218897, 0.01041831, 0.0116289]
    - [0.01041831, 0.01288048, 0.01087022]
    - [0.0116289, 0.01087022, 0.01131987]
    samples: 135
    patches: 4
  orange:
    mean: [1.44718, 0.60986, 0.22534]
    cov:
    - [0.01883023, 0.00993791, 0.00632295]
    - [0.00993791, 0.00929502, 0.00916654]
    - [0.00632295, 0.00916654, 0.01051391]
    samples: 112
    patches: 3
  yellow:
    mean: [1.2985, 1.28734, 0.56072]
    cov:
    - [0.0193117, 0.01894249, 0.01357645]
    - [0.01894249, 0.01858065, 0.01331271]
    - [0.01357645, 0.01331271, 0.01210296]
    samples: 110
    patches: 3
  blue:
    mean: [0.37923, 0.68743, 1.16102]
    cov:
    - [0.00751047, 0.00860019, 0.01068129]
    - [0.00860019, 0.0098512, 0.01223903]
    - [0.01068129, 0.01223903, 0.01521078]
    samples: 110
    patches: 3
measurement_model:
  green: {green: 0.942856, orange: 0.014286, yellow: 0.014286, blue: 0.014286, nothing: 0.014286}
  orange: {green: 0.018182, orange: 0.927272, yellow: 0.018182, blue: 0.018182, nothing: 0.018182}
  yellow: {green: 0.017857, orange: 0.017857, yellow: 0.928572, blue: 0.017857, nothing: 0.017857}
  blue: {green: 0.018868, orange: 0.018868, yellow: 0.018868, blue: 0.924528, nothing: 0.018868}
confusion_counts:
  green: {green: 65, orange: 0, yellow: 0, blue: 0, nothing: 0}
  orange: {green: 0, orange: 50, yellow: 0, blue: 0, nothing: 0}
  yellow: {green: 0, orange: 0, yellow: 51, blue: 0, nothing: 0}
  blue: {green: 0, orange: 0, yellow: 0, blue: 48, nothing: 0}
detection: {patches: 13, patches_entered: 13, frames_per_patch: 59.0, frames_to_enter: 5.0, wrong_colour_frames: 0, background_frames: 1033,
  background_read_as_colour: 0, patch_frames_read: 0.9022, recommended_enter_frames: 2, frames: 1790}
accuracy:
  frames_right: 1.0
  double_checks_right: 1.0
  labels_match_truth: 13/13
  per_colour:
    green: {patches: 4, frames: 135, frames_right: 1.0, double_checks: 65, double_checks_right: 1.0}
    orange: {patches: 3, frames: 112, frames_right: 1.0, double_checks: 50, double_checks_right: 1.0}
    yellow: {patches: 3, frames: 110, frames_right: 1.0, double_checks: 51, double_checks_right: 1.0}
    blue: {patches: 3, frames: 110, frames_right: 1.0, double_checks: 48, double_checks_right: 1.0}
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
    t_s: [16.43, 19.13]
    true_office: 2
  - office: 3
    colour: yellow
    t_s: [22.13, 25.03]
    true_office: 3
  - office: 4
    colour: blue
    t_s: [31.63, 34.5]
    true_office: 4
  - office: 5
    colour: green
    t_s: [37.5, 40.23]
    true_office: 5
  - office: 6
    colour: orange
    t_s: [44.3, 47.3]
    true_office: 6
  - office: 7
    colour: yellow
    t_s: [51.8, 54.63]
    true_office: 7
  - office: 8
    colour: blue
    t_s: [59.03, 61.93]
    true_office: 8
  - office: 9
    colour: blue
    t_s: [65.9, 68.8]
    true_office: 9
  - office: 10
    colour: orange
    t_s: [72.8, 75.83]
    true_office: 10
  - office: 11
    colour: yellow
    t_s: [81.2, 84.1]
    true_office: 11
  - office: 0
    colour: green
    t_s: [86.63, 89.4]
    true_office: 0
notes: []
