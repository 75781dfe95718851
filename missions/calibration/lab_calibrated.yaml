# Colour calibration for missions/lab_calibrated.yaml, written by `mission calibrate` on 2026-12-13T23:13:40
# from a simulated lap (seed 1, light: fluorescent, then 1 change).
# Lap: 13 patches matched to the map; patch-middle frames read right: 100.0%, double-checks read right: 100.0%, labels agree with the simulator for 13/13 patches.
# Use it from the mission:
#   colours: {method: calibrated, file: calibration/lab_calibrated.yaml}
#   localization: {measurement_model: calibration, ...}
format: 1
created: '2026-12-13T23:13:40'
source: {kind: sim, mission: missions/lab_calibrated.yaml, seed: 1, lighting: 'fluorescent, then 1 change'}
map: [green, orange, green, yellow, blue, green, orange, yellow, blue, blue, orange, yellow]
space: floor_line
floor: [128.59, 133.05, 126.84]
line: [60.17, 62.69, 61.77]
spread: 0.05
brightness: 0.06
gate: 5.0
margin: 1.5
read_share: 0.9216
classes:
  green:
    mean: [0.61784, 0.98353, 0.70533]
    cov:
    - [0.00283951, 0.00347281, 0.00290482]
    - [0.00347281, 0.00425241, 0.0035457]
    - [0.00290482, 0.0035457, 0.00300132]
    samples: 135
    patches: 4
  orange:
    mean: [1.34404, 0.65963, 0.34615]
    cov:
    - [0.00376868, 0.00263052, 0.00212351]
    - [0.00263052, 0.00184153, 0.00147774]
    - [0.00212351, 0.00147774, 0.00120824]
    samples: 107
    patches: 3
  yellow:
    mean: [1.20634, 1.19578, 0.66506]
    cov:
    - [0.00372877, 0.00370338, 0.0027604]
    - [0.00370338, 0.00368465, 0.00272826]
    - [0.0027604, 0.00272826, 0.00207959]
    samples: 102
    patches: 3
  blue:
    mean: [0.50011, 0.73068, 1.11206]
    cov:
    - [0.000353153, 0.000411501, 0.000491817]
    - [0.000411501, 0.000481669, 0.00057553]
    - [0.000491817, 0.00057553, 0.000712638]
    samples: 103
    patches: 3
measurement_model:
  green: {green: 0.942028, orange: 0.014493, yellow: 0.014493, blue: 0.014493, nothing: 0.014493}
  orange: {green: 0.018868, orange: 0.924528, yellow: 0.018868, blue: 0.018868, nothing: 0.018868}
  yellow: {green: 0.018868, orange: 0.018868, yellow: 0.924528, blue: 0.018868, nothing: 0.018868}
  blue: {green: 0.018519, orange: 0.018519, yellow: 0.018519, blue: 0.925924, nothing: 0.018519}
confusion_counts:
  green: {green: 64, orange: 0, yellow: 0, blue: 0, nothing: 0}
  orange: {green: 0, orange: 48, yellow: 0, blue: 0, nothing: 0}
  yellow: {green: 0, orange: 0, yellow: 48, blue: 0, nothing: 0}
  blue: {green: 0, orange: 0, yellow: 0, blue: 49, nothing: 0}
detection: {patches: 13, patches_entered: 13, frames_per_patch: 56.0, frames_to_enter: 4.0, wrong_colour_frames: 0, background_frames: 1186,
  background_read_as_colour: 0, patch_frames_read: 0.9216, recommended_enter_frames: 2, frames: 1913}
accuracy:
  frames_right: 1.0
  double_checks_right: 1.0
  labels_match_truth: 13/13
  per_colour:
    green: {patches: 4, frames: 135, frames_right: 1.0, double_checks: 64, double_checks_right: 1.0}
    orange: {patches: 3, frames: 107, frames_right: 1.0, double_checks: 48, double_checks_right: 1.0}
    yellow: {patches: 3, frames: 102, frames_right: 1.0, double_checks: 48, double_checks_right: 1.0}
    blue: {patches: 3, frames: 103, frames_right: 1.0, double_checks: 49, double_checks_right: 1.0}
lap:
  first_office: 0
  patches:
  - office: 0
    colour: green
    t_s: [1.1, 3.73]
    true_office: 0
  - office: 1
    colour: orange
    t_s: [5.8, 8.6]
    true_office: 1
  - office: 2
    colour: green
    t_s: [10.63, 13.33]
    true_office: 2
  - office: 3
    colour: yellow
    t_s: [15.4, 18.2]
    true_office: 3
  - office: 4
    colour: blue
    t_s: [28.6, 31.33]
    true_office: 4
  - office: 5
    colour: green
    t_s: [33.6, 36.23]
    true_office: 5
  - office: 6
    colour: orange
    t_s: [46.9, 49.73]
    true_office: 6
  - office: 7
    colour: yellow
    t_s: [51.8, 54.53]
    true_office: 7
  - office: 8
    colour: blue
    t_s: [56.7, 59.43]
    true_office: 8
  - office: 9
    colour: blue
    t_s: [61.43, 64.23]
    true_office: 9
  - office: 10
    colour: orange
    t_s: [74.7, 77.53]
    true_office: 10
  - office: 11
    colour: yellow
    t_s: [79.6, 82.3]
    true_office: 11
  - office: 0
    colour: green
    t_s: [92.9, 95.53]
    true_office: 0
notes: []
