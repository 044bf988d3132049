# contactd configuration for the KUKA LWR4+ reference model.
# Paths are relative to this file.  Unknown keys and out-of-range values are
# errors that name the key.  Units beside every value.

robot:
  urdf: lwr4plus/lwr4plus.urdf
  gravity: [0.0, 0.0, -9.81]       # m/s^2 in the base frame (URDF root); a wall or ceiling mount is a change here
  # Message -> URDF convention per joint: q_urdf = sign * q_msg + offset (qdot and tau take the sign).
  joint_sign: [1, 1, 1, 1, 1, 1, 1]
  joint_offset: [0, 0, 0, 0, 0, 0, 0]   # rad

lcm:
  url: "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304"   # ttl=0 keeps traffic on this host; 4 MB socket buffer for bursts
  queue_capacity: 1000                     # messages buffered per subscription (bursts)

channels:
  joint_state: JOINT_STATE
  residual: CONTACT_RESIDUAL
  pinv: CONTACT_PINV
  cpf: CONTACT_CPF
  particles: CONTACT_PARTICLES
  status: CONTACT_STATUS
  particles_decimation: 50    # samples between particle messages (0: none)
  status_rate: 5.0            # Hz

input:
  limit_margin: 0.2           # rad beyond the URDF joint limits before a sample is rejected
  max_velocity: 10.0          # rad/s
  max_torque: 1000.0          # N m
  max_gap: 0.05               # s; a longer gap restarts the residual and the filter; a source silent this long may be replaced
  max_lead: 0.005             # s a sample's clock may run ahead of its arrival beyond what the stream did so far
  timeline_confirm: 20        # consecutive consistent samples that confirm a new timeline or source
  require_source: false       # true: refuse joint_state_t, accept only joint_state_v2_t (source id, sequence)
  auth_key_file: ""           # HMAC-SHA256 key (owner-only file, >= 16 bytes): every message must carry a valid MAC

realtime:
  mode: "off"                 # off | try (warn and go on) | enforce (refuse to start)
  lock_memory: true           # mlockall
  priority: 0                 # SCHED_FIFO priority (1-99), 0 = leave the scheduler alone
  cpu: -1                     # pin the loop to this CPU, -1 = any

observer:
  gain: 100.0                 # K_O, 1/s, one value or one per joint: the residual's bandwidth
  output_filter: 0.005        # s, low-pass on r against the velocity noise K_O M n_qdot (0: the paper's raw r)
  bias_time_constant: 0.0     # s: without contact the residual's slow mean (sensor offset, model error) is
                              #   tracked and subtracted, frozen during a contact (0: off; 2.0 on a real arm)
  warmup: 0.2                 # s after start or a gap: the baseline settles, no contact is declared
  friction:                   # tau_fric in beta (eq. 2); empty = none (the simulated plant has none)
    smoothing_velocity: 0.01  # rad/s, Coulomb term's tanh width

detector:
  # Threshold per joint and sample: base + k_sigma * sigma, with sigma the
  # residual's noise predicted from the sensor noise (see README).
  base_threshold: 0.05        # N m: allowance for model error (the simulated plant has none; raise it on a real arm)
  k_sigma: 5.0
  torque_noise: 0.1           # N m, joint torque sensor noise (std)
  velocity_noise: 0.001       # rad/s, velocity noise (std)
  release_ratio: 0.5          # contact ends when every |r_j| < ratio * threshold ...
  min_on_samples: 3           # ... consecutive samples over threshold to start a contact
  min_off_samples: 50         # ... consecutive samples below release to end it
  significance: 1.0           # isolation: |r_j| > significance * threshold is significant

pinv:
  rank_tolerance: 0.001       # singular values < tol * sigma_max of J_i are dropped
  min_force: 0.5              # N: below it the line of action is not located
  tie_tolerance: 0.2          # N m: among candidate links whose fit is this close to the best, the most proximal

cpf:
  enabled: true
  num_particles: 200
  particles_per_cycle: 25     # one iteration = num_particles / particles_per_cycle samples
  init_std: 0.02              # m, initial spread around the pseudoinversion point (eq. 7)
  motion_std: 0.002           # m, random walk per iteration (eq. 9)
  meas_scale: 1.0             # Sigma_meas = meas_scale^2 (sigma_j^2 + model_error^2) (eq. 10), sigma_j the residual's noise
  model_error: 0.05           # N m, model torque error added to the noise in quadrature
  force_prior: 100.0          # N, std of a zero-mean prior per force component (bounds unobservable directions)
  window: 6.0                 # s of residual evidence, point fixed on the link, force fixed in base (0: current sample only)
  window_samples: 30          # snapshots over the window (independent noise when >> 1/K_O apart)
  steady_interval: 0.05       # s: a snapshot is taken only while |r(t) - r(t - interval)| ...
  steady_tolerance: 0.05      # ... <= this * |r(t)| (a ramping force stays out of the window)
  push_only: true             # the force must push into the surface
  friction_coefficient: 0.0   # > 0: force within this friction cone instead
  neighbour_links: true       # particles on every candidate link
  uniform_share: 0.05         # share re-drawn over the candidate surfaces each iteration
  structure_hypotheses: true  # seed the other surface points on the concurrent-axes ray
  hypothesis_share: 0.15
  mode_preserving: true       # resample within modes
  min_mode_share: 0.15
  keep_probability: 0.02
  cluster_radius: 0.045       # m
  laplace_step: 0.003         # m, finite-difference step of the cost curvature behind each mode's spread
  max_spread: 0.15            # m, cap on a reported spread
  probability_smoothing: 0.1  # s
  switch_ratio: 1.5           # the published mode changes only when another is this much more probable
  paper_mode: false           # true: the paper's plain filter, for comparison
  seed: 1
