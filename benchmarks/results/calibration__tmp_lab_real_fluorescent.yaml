# Colour calibration for /work/main/missions/_tmp_lab_real.yaml, written by `mission calibrate` on 2026-12-13T22:54:41
# from a simulated lap (seed 101, light: fluorescent).
# Lap: 13 patches matched to the map; patch-middle frames read right: 100.0%, double-checks read right: 100.0%, labels agree with the simulator for 13/13 patches.
# Use it from the mission:
#   colours: {method: calibrated, file: /work/main/benchmarks/results/calibration__tmp_lab_real_fluorescent.yaml}
#   localization: {measurement_model: calibration, ...}
format: 1
created: '2026-12-13T22:54:41'
source: {kind: sim, mission: missions/_tmp_lab_real.yaml, seed: 101, lighting: fluorescent}
map: [green, orange, green, yellow, blue, green, orange, yellow, blue, blue, orange, yellow]
space: floor_line
floor: [145.52, 152.22, 133.31]
line: [71.71, 75.48, 68.05]
spread: 0.04
gate: 4.0
margin: 1.5
read_share: 0.9128
classes:
  green:
    mean: [0.60555, 0.98953, 0.69303]
    cov:
    - [0.00584683, 0.00719296, 0.00608004]
    - [0.00719296, 0.00894222, 0.00749312]
    - [0.00608004, 0.00749312, 0.00632473]
    samples: 135
    patches: 4
  orange:
    mean: [1.37375, 0.65024, 0.31522]
    cov:
    - [0.01241548, 0.00858444, 0.00707602]
    - [0.00858444, 0.00596142, 0.00493366]
    - [0.00707602, 0.00493366, 0.00409817]
    samples: 107
    patches: 3
  yellow:
    mean: [1.22878, 1.22123, 0.65235]
    cov:
    - [0.01137913, 0.01122552, 0.0087056]
    - [0.01122552, 0.01107405, 0.00858812]
    - [0.0087056, 0.00858812, 0.00666129]
    samples: 104
    patches: 3
  blue:
    mean: [0.4857, 0.73547, 1.12628]
    cov:
    - [0.00504628, 0.00581488, 0.0072447]
    - [0.00581488, 0.0067049, 0.00835768]
    - [0.0072447, 0.00835768, 0.01042203]
    samples: 106
    patches: 3
measurement_model:
  green: {green: 0.94366, orange: 0.014085, yellow: 0.014085, blue: 0.014085, nothing: 0.014085}
  orange: {green: 0.018868, orange: 0.924528, yellow: 0.018868, blue: 0.018868, nothing: 0.018868}
  yellow: {green: 0.018868, orange: 0.018868, yellow: 0.924528, blue: 0.018868, nothing: 0.018868}
  blue: {green: 0.018182, orange: 0.018182, yellow: 0.018182, blue: 0.927272, nothing: 0.018182}
confusion_counts:
  green: {green: 66, orange: 0, yellow: 0, blue: 0, nothing: 0}
  orange: {green: 0, orange: 48, yellow: 0, blue: 0, nothing: 0}
  yellow: {green: 0, orange: 0, yellow: 48, blue: 0, nothing: 0}
  blue: {green: 0, orange: 0, yellow: 0, blue: 50, nothing: 0}
detection: {patches: 13, patches_entered: 13, frames_per_patch: 57.0, frames_to_enter: 4.0, wrong_colour_frames: 0, background_frames: 1183,
  background_read_as_colour: 0, patch_frames_read: 0.9128, recommended_enter_frames: 2, frames: 1917}
accuracy:
  frames_right: 1.0
  double_checks_right: 1.0
  labels_match_truth: 13/13
  per_colour:
    green: {patches: 4, frames: 135, frames_right: 1.0, double_checks: 66, double_checks_right: 1.0}
    orange: {patches: 3, frames: 107, frames_right: 1.0, double_checks: 48, double_checks_right: 1.0}
    yellow: {patches: 3, frames: 104, frames_right: 1.0, double_checks: 48, double_checks_right: 1.0}
    blue: {patches: 3, frames: 106, frames_right: 1.0, double_checks: 50, double_checks_right: 1.0}
lap:
  first_office: 0
  patches:
  - office: 0
    colour: green
    t_s: [1.03, 3.7]
    true_office: 0
  - office: 1
    colour: orange
    t_s: [5.83, 8.63]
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
    t_s: [33.8, 36.43]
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
    t_s: [56.63, 59.5]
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
    t_s: [79.7, 82.53]
    true_office: 11
  - office: 0
    colour: green
    t_s: [93.03, 95.73]
    true_office: 0
notes: []
