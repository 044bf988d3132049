# The paper's trajectory (13) without contact: for the residual's noise floor,
# false-alarm rates and model-mismatch studies.
# Units are given beside every key. Paths are relative to this file.
# description: free text about the scenario (no effect on the run)
description: "paper trajectory, no contact"

model:
  urdf: ../lwr4plus/lwr4plus.urdf    # robot model (URDF; meshes resolved next to it)

duration: 12.6        # s, simulated time (samples at 0, dt, ..., duration)
seed: 1               # seed of the measurement noise (contact-sim --seed overrides)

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

force: null                   # no contact (see paper_link6.yaml for the keys of a force)

# Evaluation targets of this run (contact-eval --scenario, bench/accuracy.py):
# method -> metric -> bound (metrics: contact_tools/evaluate.py).
# A contact-free run must raise no detection at all.
targets:
  pinv: {detections: 0, residual_in_contact: 0}
  cpf: {detections: 0, residual_in_contact: 0}
