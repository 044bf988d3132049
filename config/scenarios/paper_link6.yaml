# The paper's link-6 experiment (Sect. III-1), simulated: trajectory (13) with
# a 20 N push on the wrist housing of link 6 from 2 s to 10 s.
# Units are given beside every key. Paths are relative to this file.
# description: free text about the scenario (no effect on the run)
description: "paper link-6 case: 20 N at (-0.043, -0.0495, -0.023) m on lwr_link_6, normal tilted 25 deg"

model:
  urdf: ../lwr4plus/lwr4plus.urdf    # robot model (URDF; meshes resolved next to it)

duration: 12.6        # s, simulated time (samples at 0, dt, ..., duration)
seed: 6               # seed of the measurement noise (contact-sim --seed overrides)

trajectory:
  # paper: q(t) = q0 + 0.1 (1 - cos t) rad on every joint (eq. 13), with
  #   q0 = (0, 0, 0, pi/2, 0, 0, pi/4) rad in URDF convention.
  # hold: constant q0 (key q0, rad).
  # cosine: q0 + amplitude (1 - cos(omega t)) (keys q0 rad, amplitude rad,
  #   omega rad/s; each one number for every joint or a list of 7).
  type: paper

controller:           # ideal plant only (geared: plant.joint_stiffness); kept for plant.model: ideal
  # computed torque: tau = RNEA(q, v, qdd_d + kp e + kd e_dot)
  # The gains act on accelerations, so the joint stiffness is M(q) kp: in
  # low-inertia directions (link 2 spinning about the aligned axes 1 and 3)
  # it is small, and a 20-30 N push moves the arm by ~1e-2 rad with these
  # gains (by ~0.1-0.25 rad with kp = 400, kd = 40).
  kp: 4000.0          # 1/s^2 (one number or 7): omega_n = 63.2 rad/s = 10.1 Hz
  kd: 126.5           # 1/s (one number or 7): critically damped, 2 sqrt(kp)
  feedback: measured  # measured (quantised q, noisy v, as a real robot) or true (plant state)

integration:
  substep: 0.00025    # s, largest RK4 step (shortened to divide the sample period
                      #   and, with plant friction, to resolve its time constant)

measurement:
  sample_period: 0.001        # s (1 kHz)
  torque_noise_std: 0.1       # N m, Gaussian noise on the measured torque tau_m
  velocity_noise_std: 0.001   # rad/s, Gaussian noise on the measured velocity
  position_quantum: 1.0e-5    # rad, the measured position is rounded to a multiple (0: off)
  torque_bias: 0.0            # N m (one number or 7), torque-sensor offset at t = 0
  torque_bias_drift: 0.0      # N m per minute (one number or 7), its linear drift

plant:                        # the simulated arm and its mismatch with the model
  # geared (the default): (M(q) + B) qdd + h = tau_m - tau_fric + J^T f, B the
  #   reflected rotor inertia; tau_m = RNEA_nominal(q, v, qdd_d) (with B) +
  #   K e + D e_dot, K = joint_stiffness, D = 2 sqrt(K (M_jj(q0) + B_j)); the
  #   link-side torque sensors measure tau_J = tau_m - tau_fric - B qdd.
  # ideal: rigid links under the computed-torque controller above, the
  #   measured torque is the commanded one (the plant of the figures before
  #   the geared one; set model: ideal and drop the geared-only keys).
  # Here the model is exact: no mismatch, no sensor offsets (the keys of a
  #   mismatched arm: geared_contact_free.yaml, lwr4plus_like.yaml).
  model: geared
  torque_source: link_sensor  # link_sensor (tau_J, as on the LWR4+) or motor_current (tau_m)
  rotor_inertia: 0.2          # kg m^2 (one number or 7), B = gear ratio^2 x motor inertia
                              #   (an assumption of order 0.1-0.3, not a datasheet value)
  joint_stiffness: 4000.0     # N m/rad (one number or 7), motor-side position gain K
  viscous_friction: 0.0       # N m s/rad (one number or 7), motor side, not in tau_J
  coulomb_friction: 0.0       # N m (one number or 7), motor side, not in tau_J
  coulomb_smoothing: 0.05     # rad/s, sign(v) is replaced by tanh(v / this)
  mismatch:                   # the PLANT's bodies differ; the controller keeps the URDF's
    scale: 1.0                # factor on every link mass and inertia
    # Per link, random draw (seed, mass, com, inertia, rotation_deg): see
    #   geared_contact_free.yaml.

force:                        # a pure force on the robot (omit or null: none)
  link: lwr_link_6            # URDF link it acts on
  point: [-0.043, -0.0495, -0.023]  # m, contact point in the link frame (the paper's p_c)
  project_to_surface: true    # replace the point by the closest point of the link mesh
  magnitude: 20.0             # N, full magnitude
  onset: 2.0                  # s, the ramp up starts (0 N)
  ramp: 0.2                   # s, linear ramp up (2.0-2.2 s) and down (9.8-10.0 s)
  end: 10.0                   # s, the ramp down ends (0 N again)
  direction:
    # normal_tilt: the inward surface normal n at the point, tilted by
    #   tilt_deg towards t = (a x n)/|a x n|, a the link's joint axis: d = cos(a) n + sin(a) t,
    #   fixed in the base frame at the link pose of the trajectory at onset.
    #   (Without project_to_surface, n is the normal at the closest mesh point.)
    #   Sign: a positive tilt turns the push right-handedly about +a; where
    #   n points at the link axis the push's moment about +a is then
    #   -r |f| sin(a), r the distance from the axis (clockwise seen from +z).
    # Here: the closest mesh point lies on the joint-6 housing (a cylinder about
    #   y_6), n_in = (0.882, 0, 0.471); at the onset the push's moment about
    #   z_6 (through the link origin) is +0.0184 m x |f| (+0.37 N m at 20 N);
    #   the untilted normal would give +0.0396 m x |f|.
    # base / link: key vector [x, y, z] (normalised), constant in that frame.
    type: normal_tilt
    tilt_deg: 25.0            # deg, in (-89, 89)

# Evaluation targets of this run (contact-eval --scenario, bench/accuracy.py):
# method -> metric -> bound; "link" must equal its bound, "min_X" bounds X
# from below, any other metric from above (metrics: contact_tools/evaluate.py).
# Link 6: both methods locate the point and force.
targets:
  pinv: {link: 6, point_cm: 1.0, force_pct: 5.0, delay_ms: 10.0}
  cpf: {link: 6, point_cm: 0.5, force_pct: 5.0, delay_ms: 10.0}
