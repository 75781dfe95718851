# Colour calibration for missions/lab_calibrated.yaml, written by `mission calibrate` on 2026-12-15T11:03:56
# from a simulated lap (seed 1, light: fluorescent, then 1 change).
# Lap: 13 patches matched to the map; patch-middle frames read right: 100.0%, double-checks read right: 100.0%, labels agree with the simulator for 13/13 patches.
# Use it from the mission:
#   colours: {method: calibrated, file: calibration/lab_calibrated.yaml}
#   localization: {measurement_model: calibration, ...}
format: 1
created: '2026-12-15T11:03:56'
source: {kind: sim, mission: missions/lab_calibrated.yaml, seed: 1, lighting: 'fluorescent, then 1 change'}
map: [green, orange, green, yellow, blue, green, orange, yellow, blue, blue, orange, yellow]
space: floor_line
floor: [128.77, 133.35, 127.03]
line: [60.78, 63.62, 61.17]
spread: 0.05
brightness: 0.02
gate: 5.0
margin: 1.5
read_share: 0.956
classes:
  green:
    mean: [0.60809, 0.97507, 0.6989]
    cov:
    - [0.000598367, 0.00076783, 0.000655481]
    - [0.00076783, 0.000990692, 0.000835589]
    - [0.000655481, 0.000835589, 0.000845062]
    samples: 135
    patches: 4
  orange:
    mean: [1.34136, 0.65229, 0.34817]
    cov:
    - [0.00370757, 0.00254444, 0.00233505]
    - [0.00254444, 0.00176164, 0.00158428]
    - [0.00233505, 0.00158428, 0.00149855]
    samples: 100
    patches: 3
  yellow:
    mean: [1.20563, 1.1958, 0.66499]
    cov:
    - [0.00245752, 0.00235035, 0.00185235]
    - [0.00235035, 0.00225952, 0.0017449]
    - [0.00185235, 0.0017449, 0.00146724]
    samples: 101
    patches: 3
  blue:
    mean: [0.49294, 0.7216, 1.10828]
    cov:
    - [5.80253e-05, 6.32021e-05, 3.56797e-05]
    - [6.32021e-05, 7.03429e-05, 3.75816e-05]
    - [3.56797e-05, 3.75816e-05, 3.64422e-05]
    samples: 100
    patches: 3
measurement_model:
  green: {green: 0.942028, orange: 0.014493, yellow: 0.014493, blue: 0.014493, nothing: 0.014493}
  orange: {green: 0.018519, orange: 0.925924, yellow: 0.018519, blue: 0.018519, nothing: 0.018519}
  yellow: {green: 0.018868, orange: 0.018868, yellow: 0.924528, blue: 0.018868, nothing: 0.018868}
  blue: {green: 0.018519, orange: 0.018519, yellow: 0.018519, blue: 0.925924, nothing: 0.018519}
confusion_counts:
  green: {green: 64, orange: 0, yellow: 0, blue: 0, nothing: 0}
  orange: {green: 0, orange: 49, yellow: 0, blue: 0, nothing: 0}
  yellow: {green: 0, orange: 0, yellow: 48, blue: 0, nothing: 0}
  blue: {green: 0, orange: 0, yellow: 0, blue: 49, nothing: 0}
detection: {patches: 13, patches_entered: 13, frames_per_patch: 54.0, frames_to_enter: 4.0, wrong_colour_frames: 0, background_frames: 1203,
  background_read_as_colour: 0, patch_frames_read: 0.956, recommended_enter_frames: 2, frames: 1907}
accuracy:
  frames_right: 1.0
  double_checks_right: 1.0
  labels_match_truth: 13/13
  per_colour:
    green: {patches: 4, frames: 135, frames_right: 1.0, double_checks: 64, double_checks_right: 1.0}
    orange: {patches: 3, frames: 100, frames_right: 1.0, double_checks: 49, double_checks_right: 1.0}
    yellow: {patches: 3, frames: 101, frames_right: 1.0, double_checks: 48, double_checks_right: 1.0}
    blue: {patches: 3, frames: 100, frames_right: 1.0, double_checks: 49, double_checks_right: 1.0}
lap:
  first_office: 0
  patches:
  - office: 0
    colour: green
    t_s: [1.03, 3.7]
    true_office: 0
  - office: 1
    colour: orange
    t_s: [5.83, 8.43]
    true_office: 1
  - office: 2
    colour: green
    t_s: [10.6, 13.23]
    true_office: 2
  - office: 3
    colour: yellow
    t_s: [15.4, 18.1]
    true_office: 3
  - office: 4
    colour: blue
    t_s: [28.6, 31.23]
    true_office: 4
  - office: 5
    colour: green
    t_s: [33.43, 36.13]
    true_office: 5
  - office: 6
    colour: orange
    t_s: [46.83, 49.53]
    true_office: 6
  - office: 7
    colour: yellow
    t_s: [51.7, 54.33]
    true_office: 7
  - office: 8
    colour: blue
    t_s: [56.53, 59.13]
    true_office: 8
  - office: 9
    colour: blue
    t_s: [61.3, 64.0]
    true_office: 9
  - office: 10
    colour: orange
    t_s: [74.6, 77.23]
    true_office: 10
  - office: 11
    colour: yellow
    t_s: [79.4, 82.03]
    true_office: 11
  - office: 0
    colour: green
    t_s: [92.6, 95.23]
    true_office: 0
notes: []
spacing_m: [0.7679, 0.7597, 0.7596, 2.2182, 0.7679, 2.2472, 0.7761, 0.7703, 0.7579, 2.2374, 0.7674, 2.2169]
