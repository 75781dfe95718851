# The ROB301 report's system, reproduced as faithfully as a mission file allows
# (../shared/reference/seed-report-ROB301.md). Every number below is the report's.
# It is the baseline that missions/lab.yaml improves on; keep it as it is.
name: ROB301 seed (report reproduction)
description: >
  P line following on the darkest column, Table 1 RGB thresholds, Tables 3-4 Bayes models,
  0.5 s double-check, timed 90 degree delivery turn, deliver at confidence > 0.5.

map:
  # Figure 1 / the code's b_add, g_add, y_add, o_add: office 0 is reached first.
  offices: [green, orange, green, yellow, blue, green, orange, yellow, blue, blue, orange, yellow]
  start_before: 0
targets: [4, 6, 8]                 # self.goal

colours:
  method: thresholds               # Table 1, tried in get_color's order: blue, orange, yellow, green
  classes:
    blue:   {r: [0, 60],    g: [50, 170],  b: [155, 255]}
    orange: {r: [215, 255], g: [15, 165],  b: [0, 5]}
    yellow: {r: [180, 255], g: [140, 255], b: [0, 5]}
    green:  {r: [0, 180],   g: [140, 255], b: [0, 5]}

perception:
  line:
    method: column                 # index of the darkest column of the band mean (course camera node)
    band: {rows: [0.85, 1.0]}
    smoothing_px: 10
  colour:
    band: {rows: [0.4, 0.6]}

localization:
  state_model:                     # Table 3: p(x_k+1 = x_k + d | u), d = -1, 0, +1
    offsets: [-1, 0, 1]
    forward:  [0.05, 0.10, 0.85]
    stay:     [0.05, 0.90, 0.05]
    backward: [0.85, 0.10, 0.05]
  measurement_model:               # Table 4, read by columns: p(z | true colour)
    blue:   {blue: 0.60, green: 0.20, yellow: 0.05, orange: 0.05, nothing: 0.10}
    green:  {blue: 0.20, green: 0.60, yellow: 0.05, orange: 0.05, nothing: 0.10}
    yellow: {blue: 0.05, green: 0.05, yellow: 0.65, orange: 0.15, nothing: 0.10}
    orange: {blue: 0.05, green: 0.05, yellow: 0.20, orange: 0.60, nothing: 0.10}
  control: forward                 # self.u = 1
  prior: uniform                   # [1/12] * 12
  deliver_confidence: 0.5          # conf > 0.5
  min_updates: 0
  uniform_mix: 0.0

line_following:
  controller: {kind: p, kp: 0.002, max_angular: 1.82}
  cruise_speed: 0.03
  setpoint_px: 320
  lost_line: {speed: 0.03, timeout_s: 1000}   # the report has no lost-line handling

patch_detection: {enter_frames: 1, clear_frames: 1}

double_check:                      # forward(); sleep(0.5); read again
  speed: 0.03
  duration_s: 0.5
  readings: 1

crossing:                          # forward(); sleep(9)
  mode: timed
  speed: 0.03
  duration_s: 9.0

delivery:                          # forward 4.5 s, turn(), forward 4.5 s
  approach_speed: 0.03
  approach_s: 4.5
  turn_deg: 90                     # 0.2 rad/s for (pi/4)/0.1 s
  angular_speed: 0.2
  turn_control: timed
  pause_s: 1.0
  depart_speed: 0.03
  depart_s: 4.5

stop_when:                         # the report's loop ran until t = 400 s on a short track; on our
  all_delivered: true              # 15 m loop at 0.03 m/s one lap takes ~500 s, so stop when
  time_s: 1500                     # delivered, with a time limit as the guard

safety: {stale_frame_s: 0.5}
runner: {tick_hz: 20}              # rospy.Rate(20)

robot:
  backend: turtlebot
  port: /dev/ttyACM0

sim:
  world:
    kind: generated
    width_m: 5.0
    height_m: 3.0
    corner_radius_m: 0.6
    patch_length_m: 0.3            # the timed 9 s crossing (0.27 m) must clear a patch
    patch_width_m: 0.5
  # Saturated colours as the report's lab camera saw them once tuned (inside Table 1's boxes).
  palette:
    floor:  [200, 200, 200]
    line:   [25, 25, 25]
    blue:   [25, 105, 215]
    orange: [240, 90, 0]
    yellow: [225, 205, 0]
    green:  [60, 195, 0]
  noise_sigma: 3.0
  edge_blur_m: 0.01
  start_offset_m: 0.3
