# An arm "like the LWR4+" (issue 8): the geared plant with a seeded random
# mismatch of every link (mass +-15 %, centre of mass +-1 cm per axis,
# principal moments +-15 % with the principal axes turned by up to 5 deg)
# and seeded per-joint torque-sensor offsets (up to +-0.4 N m) drifting by up
# to 0.1 N m per minute. contactd runs the URDF's nominal model against it.
# Here: 60 s of the paper's trajectory (13) without contact. bench/real_arm.py
# and contact-demo take this arm (plant and measurement sections) and change
# only the seeds, the trajectory, the duration and the force.
# Units are given beside every key. Paths are relative to this file.
# description: free text about the scenario (no effect on the run)
description: "an arm like the LWR4+: seeded link mismatch, sensor offsets and drift; 60 s of trajectory (13), no contact"

model:
  urdf: ../lwr4plus/lwr4plus.urdf    # robot model (URDF; meshes resolved next to it)

duration: 60.0        # s, simulated time (samples at 0, dt, ..., duration)
seed: 21              # seed of the measurement noise (contact-sim --seed overrides)

trajectory:
  # paper: q(t) = q0 + 0.1 (1 - cos t) rad on every joint (eq. 13).
  # hold / cosine: see paper_link6.yaml. fourier: key file, a contact-excite
  #   coefficients YAML (relative to this file), played from t = 0 and
  #   repeated with its period.
  type: paper

integration:
  substep: 0.00025    # s, largest RK4 step (shortened to divide the sample period
                      #   and, with plant friction, to resolve its time constant)

measurement:
  sample_period: 0.001        # s (1 kHz)
  torque_noise_std: 0.1       # N m, Gaussian noise on the measured torque
  velocity_noise_std: 0.001   # rad/s, Gaussian noise on the measured velocity
  position_quantum: 1.0e-5    # rad, the measured position is rounded to a multiple (0: off)
  torque_bias: 0.0            # N m (one number or 7), explicit torque-sensor offset at t = 0
  torque_bias_drift: 0.0      # N m per minute (one number or 7), its explicit linear drift
  torque_bias_random:         # a seeded draw ADDED to the two above, per joint:
    seed: 1                   #   numpy default_rng(seed): 7 offsets, then 7 drifts
    bias: 0.4                 # N m, offset at t = 0 uniform in +-0.4, [0, 5]
    drift: 0.1                # N m per minute, drift uniform in +-0.1, [0, 5]
  sensor_clock_start: 0.0     # s, >= 0: the sensors' clock at this run's t = 0 (offset at t:
                              #   bias + drift x (sensor_clock_start + t)); bench/real_arm.py
                              #   continues the excitation's time line with it

plant:                        # the simulated arm (keys: geared_contact_free.yaml)
  model: geared
  torque_source: link_sensor  # link-side joint torque sensors, as on the LWR4+
  rotor_inertia: 0.2          # kg m^2 (one number or 7), reflected rotor inertia B (an assumption)
  joint_stiffness: 4000.0     # N m/rad (one number or 7), motor-side position gain K
  viscous_friction: 0.5       # N m s/rad (one number or 7), motor side: not in tau_J
  coulomb_friction: 0.3       # N m (one number or 7), motor side: not in tau_J
  coulomb_smoothing: 0.05     # rad/s, sign(v) is replaced by tanh(v / this)
  mismatch:                   # the PLANT's bodies differ; the controller and contactd keep the URDF's
    scale: 1.0                # factor on every link mass and inertia (applied first)
    seed: 1                   # seed of the per-link draw (not the noise seed)
    mass: 0.15                # relative, mass x (1 + U(-0.15, 0.15))
    com: 0.01                 # m, COM + U(-0.01, 0.01) per axis
    inertia: 0.15             # relative, each principal moment x (1 + U(-0.15, 0.15))
    rotation_deg: 5.0         # deg, principal axes turned by U(-5, 5) about a random axis

force: null                   # no contact (paper_link6.yaml has the keys of a force)

# Evaluation targets of this run (contact-eval --scenario): with the nominal
# model none hold on this arm (that is the point of contact-identify); the
# targets of the identified model are printed by bench/real_arm.py.
