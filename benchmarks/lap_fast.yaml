# The speed law measured for issue 13 item 1 (benchmarks/lap_ratio.py --overrides benchmarks/lap_fast.yaml),
# merged onto missions/lab.yaml: the top speed on straights, slower only where the camera sees a curve,
# patches read and crossed at the top speed, delivery turns at the top rate braking at 6 rad/s^2.
line_following:
  cruise_speed: 0.26
  look_ahead: {start_deg: 4, full_deg: 12, curve_speed: 0.22}
double_check: {speed: 0.26}
crossing: {speed: 0.26}
delivery: {angular_speed: 1.82, turn_decel: 6.0}
