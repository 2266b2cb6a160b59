# skid-sim: the simulated low-level controller (Beckhoff loop) and platform as a process; the
# defaults (used when --config is not given). Same rules as config/skid-nmpcd.yaml: keys left out
# keep their defaults, unknown keys are errors, the whole file is validated first.
#
# Sections read by the simulator: plant, trajectory, sim (start offset), simulator. It mirrors
# config/skid-nmpcd.yaml on loopback: it receives WHEEL_COMMAND on the daemon's command_port and
# sends POSE / WHEEL_SPEEDS to the daemon's pose_port / wheel_port. The trajectory must be the
# daemon's: the simulator starts the platform at its start pose and scores tracking against it.
#
# The paper gives none of the plant's numbers: every value below is an assumption for a 6 t
# hydraulic skid-steer platform, chosen so that the plant differs from the controller's model
# (lag, dead zone, slip, noise, latency, dropouts) as DESIGN.md section 4 asks.

plant:
  # True geometry; may differ from the controller's platform section on purpose.
  wheel_radius_m: 0.5
  half_track_m: 0.95
  # Hydraulic drive per side: first-order lag from valve command to wheel speed.
  drive_time_constant_s: 0.15
  drive_dead_zone_rad_s: 0.05        # valve command below which nothing moves
  drive_max_speed_rad_s: 1.2
  drive_max_accel_rad_s2: 2.0
  # Low-level wheel-velocity loop (PI + feed-forward + dead-zone compensation) at 1 kHz.
  loop_rate_hz: 1000                 # (paper: Beckhoff 1 ms cycle)
  vel_kp: 2.0
  vel_ki: 8.0
  vel_feedforward: 1.0
  vel_integral_limit_rad_s: 0.1
  dead_zone_compensation_rad_s: 0.04
  # Slip.
  icr_expansion: 1.1                 # actual yaw rate = kinematic / 1.1
  lateral_slip_gain: 0.05            # side velocity = gain * vx * wz
  longitudinal_slip: 0.01            # fraction of wheel speed lost
  # Sensors.
  wheel_speed_noise_rad_s: 0.005     # std per wheel sample
  vslam_rate_hz: 20                  # (paper: ORB-SLAM2 at 20 Hz)
  vslam_position_noise_m: 0.01       # std
  vslam_heading_noise_rad: 0.003     # std
  vslam_latency_s: 0.06              # capture to delivery
  vslam_dropout_probability: 0.02    # per fix
  # A recorded VSLAM error (t,dx,dy,dalpha CSV: estimate minus truth in the platform's frame,
  # x forward, y left; s, m, m, rad) added to each fix before the white noise above, times
  # vslam_error_scale (>= 0), looped from t = 0 of the run (after its last row the error returns
  # to the first row's over one row spacing). "" for none; a relative path is from this file's
  # folder. config/vslam-errors/fr2_desk_orb.csv: ORB-SLAM2 on TUM RGB-D fr2_desk, 0.81 cm RMS,
  # 91 % below 0.5 Hz (docs/vslam-error.md). With it, set the white noise above to 0: the series
  # holds its own.
  vslam_error_file: ""
  vslam_error_scale: 1.0
  seed: 1

trajectory:
  name: lemniscate                   # must match config/skid-nmpcd.yaml (see there for the keys)
                                     # (a relative file path is from this file's folder)
  circle:
    diameter_m: 12.0
    speed_mps: 0.25
    laps: 1.0
    center_m: [0.0, 6.0]
    ramp_s: 8.0
  lemniscate:
    half_length_m: 9.5
    half_width_m: 5.0
    period_s: 240.0
    laps: 1
    ramp_s: 8.0
  multi_laps: 3
  rest_ends: creep                   # must match config/skid-nmpcd.yaml (retimes the start and
                                     # stop of a forward-only reference; see there)
  cruise_speed_mps: 0.25             # must match config/skid-nmpcd.yaml (a geometric path's speed)

sim:
  control_rate_hz: 1000.0            # in-process closed loop (skid-eval): controller cycle [Hz]
  duration_s: 0.0                    # ... its length [s]; 0: the trajectory's own duration
  initial_offset: [0.0, 0.0, 0.0]    # start pose relative to the reference start [m, m, rad]

simulator:
  bind_address: 127.0.0.1            # local IPv4 address of the command socket
  command_port: 47603                # WHEEL_COMMAND in (= daemon.command_port)
  pose_address: 127.0.0.1            # POSE out to the daemon (= daemon.bind_address)
  pose_port: 47601                   # (= daemon.pose_port)
  wheel_address: 127.0.0.1           # WHEEL_SPEEDS out to the daemon
  wheel_port: 47602                  # (= daemon.wheel_port)
  allowed_senders: [127.0.0.1]       # command sources accepted; [] = any
  wheel_rate_hz: 1000                # WHEEL_SPEEDS rate (paper: 1 kHz); POSE at plant.vslam_rate_hz
  command_timeout_s: 0.05            # no valid command for 50 ms: brake (assumption)
  brake_decel_rad_s2: 1.0            # setpoint ramp to zero when braking or on STOP (assumption)
  duration_s: 0                      # 0 = until SIGTERM / SIGINT (--duration-s overrides)
  sequence_restart_timeout_s: 0.5    # silence after which a lower command sequence is a restart
  auth:                              # datagram authentication (docs/protocol.md)
    key_file: ""                     # the daemon's key file (mode 0600): signs POSE and
                                     # WHEEL_SPEEDS, accepts only signed commands; "" = off
  limits:
    max_abs_position_m: 1.0e4
    max_abs_heading_rad: 1.0e4
    max_abs_wheel_speed_rad_s: 50
    max_abs_command_rad_s: 50        # commands beyond this are rejected (out_of_range)
  realtime:
    fifo_priority: 0                 # SCHED_FIFO 1..99; 0 = off
    cpu_affinity: -1                 # -1 = no pinning
    lock_memory: false
  status:
    interval_s: 1.0
    log_level: info                  # trace | debug | info | warn | error | off
    log_file: ""                     # "" = stderr
    warn_throttle_s: 1.0
