# The paper's link-6 point pressed by a 1 cm fingertip on the MuJoCo plant:
# the geared arm follows trajectory (13) while a hand holds a sphere against
# the wrist housing; MuJoCo's contact solver decides where and how hard
# (contact_tools/plant_mujoco.py). The link turns under the fingertip, which
# rolls. Every MuJoCo key is documented here; the arm keys as in
# geared_contact_free.yaml. Units beside every key; paths relative to this file.
description: "MuJoCo plant: 1 cm sphere pressing 20 N on the paper's link-6 point, friction 1.0, 300 N/m across"

model:
  urdf: ../lwr4plus/lwr4plus.urdf    # robot model; MuJoCo collides <urdf folder>/convex/ pieces

engine: mujoco        # pinocchio (default: the scripted ideal force) or mujoco (a probe touches the arm)
duration: 12.6        # s
seed: 6               # seed of the measurement noise

trajectory:
  type: paper         # paper | hold | cosine (keys: geared_contact_free.yaml)

integration:
  substep: 0.00025    # s (Pinocchio engine only; MuJoCo steps mujoco.timestep)

measurement:
  sample_period: 0.001
  torque_noise_std: 0.1
  velocity_noise_std: 0.001
  position_quantum: 1.0e-5
  torque_bias: 0.0
  torque_bias_drift: 0.0

plant:                # engine mujoco needs the geared plant (keys: geared_contact_free.yaml)
  model: geared
  torque_source: link_sensor
  rotor_inertia: 0.2          # kg m^2 -> MuJoCo joint armature
  joint_stiffness: 4000.0     # N m/rad
  viscous_friction: 0.0       # N m s/rad, applied as a generalized force (MuJoCo has none of its own)
  coulomb_friction: 0.0       # N m
  coulomb_smoothing: 0.05     # rad/s

mujoco:
  timestep: 0.0001            # s, MuJoCo's step (implicitfast), divides the sample period
  contact_timeconst: 0.001    # s, solref time constant of the probe contacts (>= 2 timesteps):
                              #   stiffer contact, smaller penetration
  contact_dampratio: 1.0      # solref damping ratio
  impratio: 10.0              # friction/normal impedance ratio (elliptic cone): less creep when sticking
  average: true               # truth = the contacts of the steps over each sample period (force-weighted
                              #   centre of pressure, mean force), tau_J a 1-ms boxcar; false: at the
                              #   sample instant
  friction_model: bristle     # bristle: MuJoCo's contacts give the normal force (condim 1), the friction
                              #   is a stick-slip spring from the point where the fingertip stuck, capped
                              #   at friction x f_n (then it slips); mujoco: MuJoCo's soft friction
                              #   (condim 3), which lets a fingertip slipping on a moving link bounce
                              #   off it (0-110 N at a 20 N push)
  tangential_stiffness: 50000.0  # N/m, bristle: tangential stiffness before slip (0.4 mm at 20 N)

probe:                        # the fingertip and the hand behind it
  shape: sphere               # sphere | capsule (a fingertip: hemispherical tip along the push)
  radius: 0.01                # m
  length: 0.04                # m, capsule only: cylinder behind the tip
  mass: 0.5                   # kg, moving mass of fingertip and hand (gravity-compensated)
  stiffness_across: 300.0     # N/m, spring across the push to the path point (a hand: hundreds)
  stiffness_along: 2000.0     # N/m, spring along the push to the hand's set point (0: a pure
                              #   force source along the push, no force loop)
  damping_ratio: 1.0          # of each spring with the probe mass
  force_time_constant: 0.005  # s, the hand's force loop moves the set point until the spring
                              #   force is the commanded one
  approach_speed: 0.02        # m/s, the hand's speed approaching and retracting (along the normal),
                              #   and until the fingertip touches (0.5 kg at 2 cm/s: a ~10 N impact)
  max_speed: 1.0              # m/s, the hand's speed limit in its force loop
  gap: 0.005                  # m, the probe starts this far off the surface, gap / speed before onset
  friction: 1.0               # Coulomb coefficient fingertip-arm

force: null                   # engine mujoco: the pushes below, no scripted force

pushes:                       # in time order; between pushes the probe is parked out of reach
  - link: lwr_link_6          # URDF link
    point: [-0.043, -0.0495, -0.023]   # m, link frame (projected onto the STL surface)
    magnitude: 20.0           # N, commanded force on the plateau
    onset: 2.0                # s, the ramp starts (the fingertip touches)
    ramp: 0.2                 # s
    end: 10.0                 # s, the ramp down ends, then the hand retracts
    direction:
      type: normal_tilt       # normal_tilt (tilt_deg about the link's joint axis, as the ideal
      tilt_deg: 25.0          #   force) or base (key vector [x, y, z])
    modulation:               # on the plateau: F = magnitude + amplitude sin(2 pi frequency t')
      amplitude: 0.0          # N (<= magnitude)
      frequency: 0.0          # Hz
    path:
      type: hold              # hold: the hand goes with the point on the moving link, pushing along
                              #   a direction fixed in the base frame at the onset (the link turns
                              #   under the fingertip, which rolls); slide: the same point moving along
                              #   the link at speed along direction; follow: point and push direction
                              #   fixed on the link; base: both fixed in the base frame (the link moves
                              #   away under the hand, which slips)
      speed: 0.0              # m/s, slide
      direction: [0.0, 0.0, 1.0]  # link frame, projected onto the tangent plane, slide
      start: 0.0              # s after the plateau starts, slide
      length: 1.0             # m, the slide stops after this

targets:
  cpf: {link: 6}
