# skid-nmpcd: the defaults (used when --config is not given). Every key is optional: a key left
# out keeps the built-in default, an unknown key is an error ("unknown key 'ocp.horizn'"), and the
# whole file is validated before anything starts (errors name the key and the bound; exit 78).
# Check a file with `skid-nmpcd --check-config --config FILE`.
#
# Sections read by the daemon: platform, ocp, solver, estimator, trajectory, daemon. The simulator
# (skid-sim) reads config/skid-sim.yaml; the two files match each other on loopback
# (127.0.0.1, ports 47601 pose / 47602 wheel speeds / 47603 commands) and must name the same
# trajectory.
#
# "paper" = value from Paz et al. 2025 (DESIGN.md section 1); "assumption" = the paper gives no
# number, chosen for a 6 t, 3.7 x 2.3 m hydraulic skid-steer platform.

platform:                      # the controller's model of the platform (all assumptions)
  wheel_radius_m: 0.5          # r (assumption)
  half_track_m: 0.95           # c, half the lateral wheel spacing (assumption, 2.3 m wide body)
  half_wheelbase_m: 1.3        # a, half the longitudinal wheel spacing (assumption, 3.7 m long)
  dead_zone_rad_s: 0.05        # wheel speed below which the drive does not move (assumption)
  dead_zone_width_rad_s: 0.01  # smoothness of the model's dead-zone step (assumption)

ocp:
  horizon: 30                  # N (paper); <= 200: the daemon's 1 ms cycle budget
  stage_dt_s: 0.1              # dt (paper)
  integrator: euler            # euler | rk4 (paper: Euler)
  q_pose: [20, 20, 12]         # Qx diagonal (paper)
  q_rate: [20, 20, 2]          # Qxd diagonal (assumption): the world-frame pose-rate error; 20 on
                               # x, y damps the speed's reaction to the estimate's VSLAM noise
                               # without a worse position (docs/velocity.md, "The change")
  r_effort: [0.2, 0.2]         # R diagonal (paper)
  q_pose_terminal: [20, 20, 12]  # QxN diagonal (paper)
  q_rate_terminal: [20, 20, 2] # QxdN diagonal (assumption, as q_rate)
  effort: deviation            # deviation: |u - u_ff|_R, from the reference's feed-forward wheel
                               # speeds (default: no lag behind the reference, position RMS
                               # 0.39 -> 0.35 cm on the circle) | absolute: |u|_R (paper: pulls
                               # the wheels towards 0, the platform lags; use it with q_rate
                               # [2, 2, 2]: 0.39 cm, with [20, 20, 2] 0.47 cm; docs/velocity.md)
  u_min: [0.1, 0.1]            # [right, left] rad/s (paper: forward only, away from the dead zone;
                               # 0 where the reference slows below it to a rest after it has
                               # moved, a pause or the end, so the platform stops with it:
                               # docs/velocity.md)
  u_max: [0.8, 0.8]            # rad/s (paper)
  du_min: [-0.2, -0.2]         # rad/s^2 (paper)
  du_max: [0.2, 0.2]           # rad/s^2 (paper)
  x_min: [-.inf, -.inf, -.inf] # [m, m, rad] (paper: no state bounds)
  x_max: [.inf, .inf, .inf]

drive:
  direction: forward_only      # forward_only: wheels in [ocp.u_min, ocp.u_max], u_min >= 0 (paper:
                               # away from the dead zone; cannot turn in place or back up) |
                               # bidirectional: wheels in [-ocp.u_max, ocp.u_max] through the dead
                               # zone (model's smooth step): turns in place to align, backs up
                               # where the reference does; u_min is then no bound
                               # (docs/drive_direction.md)
  align_heading_rad: 0.1       # bidirectional: at each start the trajectory clock waits at its
                               # join time until the heading error is within this (turns in place
                               # first at the wheels' rate bound, 9 s for 90 degrees); in (0, pi],
                               # pi = never waits (docs/drive_direction.md)

solver:
  backend: rti                 # rti (structured SQP-RTI: ~15 us, fits the 1 ms cycle) | ipopt (the
                               # paper's solver: ~0.9-1.4 ms per iteration here, overruns at 1 kHz)
  tol: 1.0e-6                  # (paper); solver tolerances in (0, 1]
  max_iter_init: 200           # converged start-up solve (paper: "many iterations")
  max_iter: 1                  # iterations per control cycle (paper: 1)
  rti:
    qp_max_iter: 30            # interior-point iterations per QP
    qp_tol: 1.0e-6             # QP tolerance of a real-time step (bounds hold to 1e-8)
    qp_tol_init: 1.0e-8        # QP tolerance of the converged start-up solve
  threading: sync              # sync: the solver runs inside each 1 ms command cycle (rti fits) |
                               # async: in its own thread; each cycle sends the newest plan's
                               # command at that time, rate-limited (README, "Solver threading")
  async:                       # used with threading: async
    max_plan_age_s: 0.05       # newest plan's estimate older than this: the fallback, counted towards
                               # daemon.max_consecutive_failures; in [2 / daemon.control_rate_hz,
                               # ocp.stage_dt_s] (= wheel_predict_s: DECEL 100 ms after the last plan)
    delay_quantile: 0.9        # delay compensation: the estimate is predicted forward by this
    max_delay_s: 0.01          # quantile of the recent solve delays, at most this (<= max_plan_age_s)
    fifo_priority: 0           # the solver thread's SCHED_FIFO priority; 0 = normal scheduling
                               # (default: a FIFO thread solving back to back, Ipopt ~1 ms per
                               # 1 ms request, trips the kernel's real-time throttling, which
                               # then stalls every FIFO thread of its CPU; README, "Solver
                               # threading"); else below daemon.realtime.fifo_priority
    cpu_affinity: -1           # -1: the CPU after the loop's when daemon.realtime.cpu_affinity pins
                               # the loop, else unpinned; >= 0: this CPU (not the loop's)
  ipopt:
    hessian: limited-memory    # limited-memory (paper: BFGS) | exact | gauss-newton
    options: {}                # extra Ipopt options on top of the tuned built-in set, e.g.
                               # {mu_init: 1e-6, linear_solver: mumps}

estimator:
  history_s: 2.0               # wheel odometry kept for latency compensation (> VSLAM latency)
  wheel_rate_hz: 1000          # expected WHEEL_SPEEDS rate; sizes the history ring
  max_odometry_gap_s: 0.05     # a longer gap between wheel samples is not integrated
  # EKF on SE(2), wheel odometry as input, delayed VSLAM fixes by replay (docs/estimation.md).
  position_noise_m: 0.01       # VSLAM fix std (the simulated plant's documented VSLAM noise)
  heading_noise_rad: 0.003     # VSLAM heading std
  adapt_fix_noise: true        # learn the fix noise (fix-to-fix displacement against odometry):
                               # the two values above are the floor, raised while the fixes are
                               # noisier (a 2.9 cm VSLAM with the 1 cm floor: 40 % of fixes gated,
                               # 0.89 cm RMS on the circle; learnt: 0.56; docs/estimation.md,
                               # "Fix noise") | false: the two values, fixed
  speed_noise_m_per_sqrt_s: 0.002       # body-velocity error the odometry misses (density)
  yaw_rate_noise_rad_per_sqrt_s: 0.001  # yaw-rate error the odometry misses (density)
  gate_chi2: 16.27             # innovation gate, 3 dof: 0.1 % of consistent fixes rejected
  max_rejected_in_row: 20      # then the pose restarts at the fix (1 s of fixes at 20 Hz)
  adapt: true                  # estimate the slip online and give it to the controller's model
  radius_scale_walk_per_sqrt_s: 0.002   # how fast the effective wheel radius may drift
  icr_expansion_walk_per_sqrt_s: 0.01   # ... the ICR expansion
  lateral_slip_walk_per_sqrt_s: 0.005   # ... the lateral slip gain [s/rad]
  # The fix's slow error (a real SLAM's, docs/vslam-error.md): a Gauss-Markov bias on the fix's
  # x, y and heading (docs/estimation.md, "Biased SLAM"); both std 0: white fix error only.
  fix_bias_position_tau_s: 60.0         # time constant of the x and y bias
  fix_bias_position_std_m: 0.0          # its stationary std, x and y each
  fix_bias_heading_tau_s: 300.0         # time constant of the heading bias
  fix_bias_heading_std_rad: 0.0         # its stationary std

trajectory:
  name: lemniscate             # circle | lemniscate | multi-lemniscate | a CSV / TUM file path
                               # (a relative path is from this file's folder, not the
                               # working directory: trajectories/bump.csv in the source tree;
                               # installed: /usr/share/skid-nmpc/config/trajectories/bump.csv)
  circle:
    diameter_m: 12.0           # (paper)
    speed_mps: 0.25            # (assumption: wheels well inside [0.1, 0.8] rad/s)
    laps: 1.0
    center_m: [0.0, 6.0]       # starts at the origin heading +x, turning left
    ramp_s: 8.0                # smooth start and stop (keeps |du| <= 0.2 rad/s^2)
  lemniscate:                  # Gerono: x = A sin(w t), y = B sin(2 w t); 19 x 10 m (paper)
    half_length_m: 9.5         # A
    half_width_m: 5.0          # B
    period_s: 240.0            # one lap (assumption)
    laps: 1
    ramp_s: 8.0
  multi_laps: 3                # laps of multi-lemniscate (assumption; the paper's long run)
  feasibility: warn            # warn | reject | rescale: a reference whose feed-forward wheel
                               # speeds or accelerations leave ocp.u_min/u_max/du_min/du_max (e.g.
                               # a turn too tight for the inner wheel at the path's speed) is
                               # reported where and by how much at start-up; reject refuses to
                               # start; rescale slows it locally into the bounds (time added per
                               # stretch reported) and warns about what slowing cannot fix
                               # (u_min forward only; docs/rescale.md)
  rest_ends: creep             # creep | keep: forward only, a start from rest (stop at rest) slower
                               # than the platform can drive (its slower wheel below u_min) is
                               # retimed: from rest at 90 % of ocp.du to the creep speed, held
                               # until the schedule is as fast, then the schedule, earlier by the
                               # time saved (start-up log); keep: as given (the platform runs
                               # ahead of the reference at u_min: the paper's start transient)
  cruise_speed_mps: 0.25       # a geometric path's speed (a file without time stamps: CSV x,y or
                               # x,y,alpha); slowed where its curvature needs it, ramped from and
                               # to rest (docs/references.md, "Geometric paths")

daemon:
  bind_address: 127.0.0.1      # local IPv4 address of the two input sockets
  pose_port: 47601             # POSE in (VSLAM or skid-sim)
  wheel_port: 47602            # WHEEL_SPEEDS in (low-level controller or skid-sim)
  command_address: 127.0.0.1   # WHEEL_COMMAND out (the Beckhoff CX2043 or skid-sim)
  command_port: 47603
  allowed_senders: [127.0.0.1] # source addresses accepted; [] = any; others are counted and dropped
  control_rate_hz: 1000        # one command per cycle (paper: 1 ms)
  pose_timeout_s: 0.25         # pose older than 5 VSLAM periods: continue on odometry (assumption; <= 1 s)
  odometry_limit_s: 1.0        # ... for at most this long, then decelerate to STOP (assumption; <= 5 s: drift)
  wheel_timeout_s: 0.1         # wheel speeds older than this: STOP (docs/safety.md, "Late wheel speeds"; <= 0.5 s)
  max_consecutive_failures: 50  # K failed / non-finite solves in a row (50 ms): DECEL to STOP
  recovery_hold_s: 0.5         # after a fault, data fresh this long: re-initialise, then RUN
  decel_rad_s2: 0.2            # stopping ramp; <= the smallest ocp.du bound magnitude and
                               # >= ocp.u_max / 10 s, so that DECEL ends within 10 s
  # Start gate and graded reaction to late wheel speeds (docs/safety.md).
  wheel_predict_s: 0.05        # wheel speeds late up to this: RUN on the plan's prediction; then
                               # DECEL until wheel_timeout_s, then STOP; >= wheel_timeout_s: no DECEL
  # Off-path guard (docs/safety.md, "Off-path guard"): in RUN, farther than this from the reference
  # being tracked for path_error_persist_s: DECEL and STOP with reason off_path, latched until a
  # restart. Each limit >= the start gate's (a start it lets through is on the path).
  max_path_error_m: 0.5
  max_path_heading_error_rad: 0.6  # (34 deg) not while a bidirectional start turns in place
  path_error_persist_s: 0.2    # beyond the limits this long in a row (one outlier fix never trips it)
  start:                       # RUN only near the reference it joins (first start, recovery, restart)
    max_position_error_m: 0.5  # else HOLD with reason start_position_error and the distance
    max_heading_error_rad: 0.35  # (20 deg) else HOLD with reason start_heading_error; with
                               # drive.direction forward_only only: bidirectional turns in place
                               # to align, so only the position limit applies there
                               # (docs/drive_direction.md)
    join: beginning            # beginning: the trajectory time it starts from (0, or the paused
                               # time after a recovery); nearest: the reference time closest to the
                               # platform (whole trajectory first, then only forward)
  recovery:                    # after DECEL / STOP (docs/safety.md, "Recovery and the trajectory clock")
    clock: pause               # pause: the reference waits where the platform stopped (the run
                               # ends late by the time lost); catch_up: the reference keeps its
                               # schedule, the recovery's start gate is against the moved
                               # reference, the controller catches up within u_max and du
  sequence_restart_timeout_s: 0.5  # silence after which a lower sequence number is a sender restart
  min_pose_quality: 0.0        # POSE below this quality is ignored
  limits:                      # plausibility limits of the decoder (docs/protocol.md)
    max_abs_position_m: 1.0e4
    max_abs_heading_rad: 1.0e4
    max_abs_wheel_speed_rad_s: 50  # > ocp.u_max (ordinary speeds must pass)
    max_abs_command_rad_s: 50      # > ocp.u_max
  realtime:                    # each best effort: a failure is reported, never fatal
    fifo_priority: 80          # SCHED_FIFO 1..99; 0 = off. Needs CAP_SYS_NICE or LimitRTPRIO
                               # (the systemd unit grants both); elsewhere a warning, normal scheduling
    cpu_affinity: -1           # pin the loop thread to this CPU; -1 = off
    lock_memory: true          # mlockall: no page faults in the loop; needs CAP_IPC_LOCK or
                               # LimitMEMLOCK (the unit), else a warning and the loop runs unlocked
  status:
    interval_s: 1.0            # status line and sd_notify STATUS period
    log_level: info            # trace | debug | info | warn | error | off
    log_file: ""               # "" = stderr (journald under systemd)
    warn_throttle_s: 1.0       # at most one warning of a kind per this
  histogram_max_us: 100000     # cycle-time histogram range (1 us bins); <= 1e6 (memory)
  auth:                        # datagram authentication (docs/protocol.md, "Authentication")
    key_file: ""               # absolute path of a 32..64-byte key, mode 0600, owned by the
                               # daemon's user or root (else exit 78); signs the commands, accepts
                               # only signed POSE / WHEEL_SPEEDS (bad_auth); "" = off
  max_send_failures: 20        # K failed command sends in a row (20 ms): send fault, STOP attempted,
                               # watchdog pings stop (systemd restarts the daemon)
  receive_buffer_bytes: 0      # SO_RCVBUF of each input socket; 0 = kernel default (the granted
                               # size is logged at start)

mission:                       # the lifecycle (docs/operator.md, "Lifecycle")
  autostart: false             # true: the start-up mission (trajectory.*) starts by itself once the
                               # data are fresh; false: it waits in HOLD ("waiting for start") for
                               # an operator's Start (skid-nmpcctl start): the packaged service never
                               # moves the platform on its own

operator:                      # the gRPC operator interface (docs/operator.md)
  enabled: true                # false: no server; the start-up mission only (with autostart)
  listen: 127.0.0.1:50051      # HOST:PORT; a remote operator station needs TLS and a token
  lease_timeout_s: 2.0         # a held lease not kept alive this long lapses
  on_lease_lost: pause         # pause | stop | continue: a mission started under a lease, when it lapses
  require_lease: false         # true: Start only with a held lease (and so a heartbeat)
  max_points: 100000           # LoadMission refuses more points
  tls_cert_file: ""            # absolute paths; both or neither (TLS on the server)
  tls_key_file: ""
  token_file: ""               # absolute path; calls must carry "authorization: Bearer <token>"
