# missions/lab_floor.yaml on a Gazebo course model (missions/worlds/lab_course/, drawn by
# missions/worlds/make_lab_course.py): the lab floor's loop as a 583 x 653 px texture stretched over a
# 5 m x 5 m <plane> (pixels 8.58 x 7.66 mm), with the tape 2 px wide, as the course's ground models are.
#   run-mission missions/lab_course.yaml --sim
name: Lab mail round (Gazebo course model)
description: >
  The ROB301 12-office loop and targets 4, 6, 8, with sub-pixel line detection, a PD
  controller at 0.18 m/s, floor-referenced nearest-colour classification, debounced patch
  detection, a sharper Bayes model with a delivery guard, and odometry-closed delivery turns.

map:
  offices: [green, orange, green, yellow, blue, green, orange, yellow, blue, blue, orange, yellow]
  start_before: 0
targets: [4, 6, 8]

colours:
  # Nearest reference colour as the camera sees it, after rescaling each channel so the floor
  # seen now matches the floor seen when the references were taken (follows light drift).
  method: nearest
  floor: [178, 172, 160]
  line: [70, 68, 66]
  classes:
    blue:   {rgb: [120, 138, 160]}
    green:  {rgb: [130, 160, 125]}
    yellow: {rgb: [185, 178, 120]}
    orange: {rgb: [200, 130, 95]}
  max_distance: 18        # RGB units; farther from every class is "nothing"
  margin: 6               # the best class must beat the runner-up by this: edge mixtures are "nothing"
  track_floor: true
  floor_tracking_rate: 0.05

perception:
  line:
    method: robust        # sub-pixel, lost-line detection, ignores coloured (patch) pixels
    band: {rows: [0.8, 1.0]}
    smoothing_px: 9
    min_contrast: 40      # the tape is ~100 grey levels darker than the floor; patches ~30
    max_chroma: 25        # floor and tape are grey; patches are not
  colour:
    band: {rows: [0.35, 0.65]}

localization:
  state_model:            # p(x_k+1 = x_k + d | u): the debounced tracker rarely double-reads or misses
    offsets: [-1, 0, 1, 2]
    forward:  [0.01, 0.03, 0.94, 0.02]
    stay:     [0.03, 0.94, 0.02, 0.01]
    backward: [0.94, 0.03, 0.02, 0.01]
  measurement_model:      # p(z | true colour): the double-checked classifier is right ~90% of the time
    blue:   {blue: 0.90, green: 0.03, yellow: 0.01, orange: 0.01, nothing: 0.05}
    green:  {blue: 0.03, green: 0.90, yellow: 0.01, orange: 0.01, nothing: 0.05}
    yellow: {blue: 0.01, green: 0.01, yellow: 0.90, orange: 0.03, nothing: 0.05}
    orange: {blue: 0.01, green: 0.01, yellow: 0.03, orange: 0.90, nothing: 0.05}
  control: forward
  prior: uniform          # do not trust where the robot was put down
  deliver_confidence: 0.9
  min_updates: 3          # 3 readings are the least that can be unique on this map
  uniform_mix: 0.005      # lets a wrong belief recover
  mismatch:               # a reading the belief says is very unlikely: re-localize, deliver only after 3 agree
    min_evidence_ratio: 0.15
    relocalize_mix: 0.5
  direction:              # colours in the reverse of the map's order (put down facing the other way): turn round
    window: 10            # the latest 10 readings ...
    bayes_factor: 1.0e+5  # ... 1e5 times likelier driven the other way round
  odometry:               # the distance driven between patches against the Gazebo ground's patch spacing
    spacing_m: world      # (on a robot: colours alone)

line_following:
  error: m                # the line's sideways offset on the floor through robot.camera: these gains hold for any
  controller: {kind: pd, kp: 30.5, kd: 3.05, max_angular: 1.5}   # lens and tilt (lab.yaml's; were 0.008, 0.0008 per px)
  cruise_speed: 0.18
  setpoint_m: 0.0
  slow_down: 0.5          # at full_scale_m (0.084 m) off the line
  lost_line:              # straight on for 4 s (bridges a gap), then search; fail, stopped, if not found
    speed: 0.05
    timeout_s: 4.0
    search: {back_up_m: 0.3, speed: 0.05, sweep_deg: 90, angular_speed: 0.6}

patch_detection: {enter_frames: 2, clear_frames: 3}

double_check:
  speed: 0.1
  duration_s: 0.15
  readings: 3

crossing:
  mode: until_clear
  speed: 0.15
  max_distance_m: 1.0
  hold_heading: true

delivery:
  turn_deg: 90
  angular_speed: 1.2
  turn_control: odometry  # turn back to the heading measured before the turn
  pause_s: 1.0

stop_when: {all_delivered: true, time_s: 600}
safety: {stale_frame_s: 0.3, reject_frozen_frames: true, reject_corrupted_frames: true, lift: {}}  # lift: stop and re-localize when picked up (IMU)
runner: {tick_hz: 20}

robot:
  backend: turtlebot
  port: /dev/ttyACM0
  baudrate: 1000000
  camera: {source: 0, width: 640, height: 480, fps: 30}

sim:
  world:
    gazebo_model: worlds/lab_course  # a Gazebo model folder (or its model.sdf), relative to this file
    start: {x_m: 1.895, y_m: 0.270, heading_deg: 104.1}   # origin at the plane's centre
  # The model's texture gives the geometry; the camera sees these (washed-out) colours.
  palette:
    floor:  [178, 172, 160]
    line:   [70, 68, 66]
    blue:   [120, 138, 160]
    green:  [130, 160, 125]
    yellow: [185, 178, 120]
    orange: [200, 130, 95]
  lighting:
    gain: 1.0
    changes:
      - {at_s: 20, gain: 0.85, cast: [1.0, 0.98, 0.94], ramp_s: 40}
  noise_sigma: 3.0
  edge_blur_m: 0.01
