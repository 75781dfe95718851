# Colour calibration for /work/main/missions/lab_calibrated.yaml, written by `mission calibrate` on 2026-12-14T01:32:35
# from a simulated lap (seed 101, light: fluorescent).
# Lap: 13 patches matched to the map; patch-middle frames read right: 100.0%, double-checks read right: 100.0%, labels agree with the simulator for 13/13 patches.
# Use it from the mission:
#   colours: {method: calibrated, file: /work/main/benchmarks/results/calibration_generated_fluorescent.yaml}
#   localization: {measurement_model: calibration, ...}
format: 1
created: '2026-12-14T01:32:35'
source: {kind: sim, mission: generated, seed: 101, lighting: fluorescent}
map: [green, orange, green, yellow, blue, green, orange, yellow, blue, blue, orange, yellow]
space: floor_line
floor: [145.54, 152.24, 133.29]
line: [67.46, 70.95, 64.07]
spread: 0.05
brightness: 0.06
gate: 5.0
margin: 1.5
read_share: 0.9154
classes:
  green:
    mean: [0.62134, 0.98907, 0.7065]
    cov:
    - [0.00544129, 0.00663199, 0.00562036]
    - [0.00663199, 0.00808518, 0.00685063]
    - [0.00562036, 0.00685063, 0.00580587]
    samples: 135
    patches: 4
  orange:
    mean: [1.35506, 0.66801, 0.35182]
    cov:
    - [0.0112071, 0.00775589, 0.00640986]
    - [0.00775589, 0.00536821, 0.00443698]
    - [0.00640986, 0.00443698, 0.00366782]
    samples: 108
    patches: 3
  yellow:
    mean: [1.21552, 1.20819, 0.67197]
    cov:
    - [0.0101316, 0.00998545, 0.00774096]
    - [0.00998545, 0.00984165, 0.00762943]
    - [0.00774096, 0.00762943, 0.00591458]
    samples: 103
    patches: 3
  blue:
    mean: [0.51621, 0.75235, 1.11929]
    cov:
    - [0.0044884, 0.00515893, 0.00642346]
    - [0.00515893, 0.00593115, 0.00738604]
    - [0.00642346, 0.00738604, 0.00919862]
    samples: 105
    patches: 3
measurement_model:
  green: {green: 0.942856, orange: 0.014286, yellow: 0.014286, blue: 0.014286, nothing: 0.014286}
  orange: {green: 0.018868, orange: 0.924528, yellow: 0.018868, blue: 0.018868, nothing: 0.018868}
  yellow: {green: 0.018868, orange: 0.018868, yellow: 0.924528, blue: 0.018868, nothing: 0.018868}
  blue: {green: 0.018519, orange: 0.018519, yellow: 0.018519, blue: 0.925924, nothing: 0.018519}
confusion_counts:
  green: {green: 65, orange: 0, yellow: 0, blue: 0, nothing: 0}
  orange: {green: 0, orange: 48, yellow: 0, blue: 0, nothing: 0}
  yellow: {green: 0, orange: 0, yellow: 48, blue: 0, nothing: 0}
  blue: {green: 0, orange: 0, yellow: 0, blue: 49, nothing: 0}
detection: {patches: 13, patches_entered: 13, frames_per_patch: 57.0, frames_to_enter: 4.0, wrong_colour_frames: 0, background_frames: 1183,
  background_read_as_colour: 0, patch_frames_read: 0.9154, recommended_enter_frames: 2, frames: 1916}
accuracy:
  frames_right: 1.0
  double_checks_right: 1.0
  labels_match_truth: 13/13
  per_colour:
    green: {patches: 4, frames: 135, frames_right: 1.0, double_checks: 65, double_checks_right: 1.0}
    orange: {patches: 3, frames: 108, frames_right: 1.0, double_checks: 48, double_checks_right: 1.0}
    yellow: {patches: 3, frames: 103, frames_right: 1.0, double_checks: 48, double_checks_right: 1.0}
    blue: {patches: 3, frames: 105, frames_right: 1.0, double_checks: 49, double_checks_right: 1.0}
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
    t_s: [10.73, 13.5]
    true_office: 2
  - office: 3
    colour: yellow
    t_s: [15.63, 18.4]
    true_office: 3
  - office: 4
    colour: blue
    t_s: [28.9, 31.7]
    true_office: 4
  - office: 5
    colour: green
    t_s: [33.8, 36.5]
    true_office: 5
  - office: 6
    colour: orange
    t_s: [47.0, 49.83]
    true_office: 6
  - office: 7
    colour: yellow
    t_s: [51.83, 54.6]
    true_office: 7
  - office: 8
    colour: blue
    t_s: [56.7, 59.5]
    true_office: 8
  - office: 9
    colour: blue
    t_s: [61.53, 64.33]
    true_office: 9
  - office: 10
    colour: orange
    t_s: [74.8, 77.63]
    true_office: 10
  - office: 11
    colour: yellow
    t_s: [79.73, 82.53]
    true_office: 11
  - office: 0
    colour: green
    t_s: [93.03, 95.7]
    true_office: 0
notes: []
