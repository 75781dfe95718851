# missions/lab.yaml with its colours learned from one lap (`mission calibrate`) and a learned
# measurement model, on a simulated camera with realistic optics and light (vignetting,
# fluorescent tubes, daylight drift; sim.lighting presets: neutral, sunny, cloudy, night,
# fluorescent).
#   mission calibrate missions/lab_calibrated.yaml --sim   # (re)learn the colours: one lap
#   run-mission missions/lab_calibrated.yaml --sim         # then run it
#   run-mission missions/lab_calibrated.yaml               # on the robot (calibrate there first, without --sim)
name: Lab mail round (calibrated colours)
description: >
  The ROB301 12-office loop and targets 4, 6, 8, with sub-pixel line detection, a PD
  controller at 0.18 m/s, colours calibrated from one lap (robust to light), debounced patch
  detection, a sharper Bayes model with a delivery guard, and odometry-closed delivery turns.

map:
  offices: [green, orange, green, yellow, blue, green, orange, yellow, blue, blue, orange, yellow]
  start_before: 0
targets: [4, 6, 8]

colours:
  # Learned from one lap by `mission calibrate`: a model per colour in a space normalised by
  # the floor and tape seen now, so light level, colour cast and glare drop out; a reading
  # that fits no colour, or straddles an edge, is "nothing". The floor and tape are followed
  # between patches (light drift).
  method: calibrated
  file: calibration/lab_calibrated.yaml
  track_floor: true
  floor_tracking_rate: 0.05

perception:
  line:
    method: robust        # sub-pixel, lost-line detection, ignores coloured (patch) pixels
    band: {rows: [0.8, 1.0]}
    smoothing_px: 9
    min_contrast: 25      # the tape is 70-150 grey levels darker than the floor; a narrow, blurred tape under dim light
                          # shows only 27-40 (random labs: tests/test_random_lab_fixes.py); a patch fills the band, no dip;
                          # a dip cut by the image's edge counts from 40 (perception.line.EDGE_MIN_CONTRAST: the floor
                          # beside a pale patch brighter than it is one)
    max_chroma: 40        # floor and tape are grey (up to ~30 under a warm light); patches are not
  colour:
    band: {rows: [0.35, 0.65]}

localization:
  state_model:            # p(x_k+1 = x_k + d | u): the debounced tracker rarely double-reads or misses
    offsets: [-1, 0, 1, 2]
    forward:  [0.01, 0.03, 0.94, 0.02]
    stay:     [0.03, 0.94, 0.02, 0.01]
    backward: [0.94, 0.03, 0.02, 0.01]
  measurement_model: calibration   # p(z | true colour): the smoothed confusion matrix of the calibration lap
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
  odometry:               # the distance driven between patches in the filter: a missed patch is predicted, a stain
    spacing_m: calibration  # not counted; the patch spacing is what the wheels drove on the calibration lap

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
    kind: generated
    width_m: 5.0
    height_m: 3.0
    corner_radius_m: 0.6
    patch_length_m: 0.4
    patch_width_m: 0.5
  # Washed-out colours, as real cameras see them (see peer lessons).
  palette:
    floor:  [178, 172, 160]
    line:   [70, 68, 66]
    blue:   [120, 138, 160]
    green:  [130, 160, 125]
    yellow: [185, 178, 120]
    orange: [200, 130, 95]
  lighting:                         # presets: neutral, sunny, cloudy, night, fluorescent
    preset: fluorescent             # the lab's tubes: greenish, 100 Hz flicker
    changes:
      - {at_s: 20, preset: cloudy, ramp_s: 40}   # then daylight through the windows takes over
  camera: {vignetting: 0.3}         # image corners 30% darker (a cheap wide-angle lens)
  noise_sigma: 3.0
  edge_blur_m: 0.01
  start_offset_m: 0.3
