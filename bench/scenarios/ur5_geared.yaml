# The Universal Robots UR5 of example-robot-data 6.0.0 on the GEARED plant with the
# exact model (no mismatch): the start pose and trajectory of bench/robots.py.
# model.urdf is the chain URDF bench/robots.py writes from contact-config's
# output (nothing off its chain).
description: "ur5, geared plant, exact model"
model:
  urdf: ur5_chain.urdf       # replaced by bench/robots.py
duration: 6.0                  # s
seed: 11
trajectory:
  type: cosine                 # q0 + amplitude (1 - cos(omega t))
  q0: [0.0, -1.2, 1.4, -1.8, -1.57, 0.3]   # rad, elbow up, wrist down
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
