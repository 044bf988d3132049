# The project's KUKA LWR4+ on the GEARED plant with the exact model (no
# mismatch): the start pose and trajectory of bench/robots.py (the paper's
# q0, eq. 13, as a cosine of 0.1 rad).
description: "lwr4plus, geared plant, exact model"
model:
  urdf: lwr4plus_chain.urdf       # replaced by bench/robots.py (its chain URDF)
duration: 6.0                  # s
seed: 11
trajectory:
  type: cosine                 # q0 + amplitude (1 - cos(omega t))
  q0: [0.0, 0.0, 0.0, 1.5707963, 0.0, 0.0, 0.7853982]   # rad, the paper's q0
  amplitude: 0.1               # rad
  omega: 1.0                   # rad/s
controller: {kp: 4000.0, kd: 126.5, feedback: measured}
integration: {substep: 0.001}
measurement:
  sample_period: 0.001
  torque_noise_std: 0.1
  velocity_noise_std: 0.001
  position_quantum: 1.0e-5
plant:
  model: geared
  torque_source: link_sensor
  rotor_inertia: 0.2
  joint_stiffness: 4000.0
  viscous_friction: 0.5
  coulomb_friction: 0.3
force: null
