# contactd configuration for the KUKA LWR4+ reference model.
# Written by `contactd --print-parameters --format yaml` from the parameter table
# (daemon/src/parameters.cpp); tests/daemon/test_parameters.sh checks that it is.
# Paths are relative to this file.  Unknown keys and out-of-range values are
# errors that name the key.  Beside every value: unit, range, meaning.
# Per-joint values: one number for every joint, or a list of one per joint.

robot:
  urdf: lwr4plus/lwr4plus.urdf # path: the robot's URDF, relative to this file (required)
  packages: {}                # {name: folder}: folders of the package:// URIs in the URDF, relative to this file
  geometry: collision         # collision | visual: which URDF geometry is a link's surface: collision (visual for a link without), or visual (collision for a link without)
  tip_link: ""                # link name or "": last link of the estimated chain; "": the single leaf of the revolute chain (links off it are folded into their parent)
  fixed_positions: {}         # rad or m, {joint: [-100, 100]}: position of a joint off the chain (a gripper's finger), folded into its parent there; a joint not named is at 0
  no_surface: []              # [link names]: moving links that have no surface (no geometry, or ignored): never a contact candidate
  gravity: [0.0, 0.0, -9.81]  # m/s^2, [-100, 100]: gravity in the base frame (URDF root): x, y, z; a wall or ceiling mount is a change here
  # Message -> URDF convention per joint: q_urdf = sign * q_msg + offset (qdot and tau take the sign).
  joint_sign: [1, 1, 1, 1, 1, 1, 1] # 1 | -1 per joint, default 1.0: sign of the message's q, qdot and tau
  joint_offset: [0, 0, 0, 0, 0, 0, 0] # rad, [-6.28319, 6.28319] per joint, default 0.0: offset per joint
  torque_offset: [0, 0, 0, 0, 0, 0, 0] # N m, [-100, 100] per joint, default 0.0: torque sensor offset per joint (URDF convention), subtracted from the measured torque (contact-identify writes it)

lcm:
  # ttl=0 keeps what contactd sends on this host; recv_buf_size: a 4 MB socket buffer for bursts.
  url: "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304" # udpm | memq | file | tcpq://..., default "udpm://239.255.76.67:7667?ttl=0": LCM provider and address; --lcm-url overrides it
  queue_capacity: 1000        # messages, [1, 1000000]: buffered per subscription (bursts)

channels:
  joint_state: JOINT_STATE    # letters, digits, _ - / . (<= 63): in: joint_state_v2_t or joint_state_t
  residual: CONTACT_RESIDUAL  # letters, digits, _ - / . (<= 63): out: residual_t
  pinv: CONTACT_PINV          # letters, digits, _ - / . (<= 63): out: contact_estimate_t, pseudoinversion
  cpf: CONTACT_CPF            # letters, digits, _ - / . (<= 63): out: contact_estimate_t, particle filter
  particles: CONTACT_PARTICLES # letters, digits, _ - / . (<= 63): out: contact_particles_t
  status: CONTACT_STATUS      # letters, digits, _ - / . (<= 63): out: contactd_status_v2_t
  particles_decimation: 50    # samples, [0, 1000000]: between particle messages (0: none)
  status_rate: 5.0            # Hz, [0.01, 1000]: status messages per second of sample time

input:
  limit_margin: 0.2           # rad, [0, 10]: beyond the URDF joint limits before a sample is rejected
  max_velocity: 10.0          # rad/s, [0, 1000]: |qdot| above it is rejected
  max_torque: 1000.0          # N m, [0, 1e+06]: |tau| above it is rejected
  max_gap: 0.05               # s, [0.0001, 10]: a longer gap restarts the residual and the filter; a source silent this long may be replaced
  max_lead: 0.005             # s, [0.0001, 10]: a sample's clock may run ahead of its arrival beyond what the stream did so far
  timeline_confirm: 20        # samples, [1, 100000]: consecutive consistent samples that confirm a new timeline or source
  require_source: false       # true | false: true: refuse joint_state_t, accept only joint_state_v2_t (source id, sequence)
  auth_key_file: ""           # path or "": HMAC-SHA256 key file (owner-only, >= 16 bytes, relative to this file): every message must carry a valid MAC; empty: no authentication

realtime:
  mode: "off"                 # off | try | enforce: off; try: warn and go on; enforce: refuse to start; --realtime overrides it
  lock_memory: true           # true | false: mlockall
  priority: 0                 # [0, 99]: SCHED_FIFO priority, 0 = leave the scheduler alone; --priority overrides it
  cpu: -1                     # [-1, 4095]: pin the loop to this CPU, -1 = any; --cpu overrides it

observer:
  gain: 100.0                 # 1/s, [0.001, 100000] per joint: K_O, the residual's bandwidth
  output_filter: 0.005        # s, [0, 1], default 0.0: low-pass on r against the velocity noise K_O M n_qdot (0: the paper's raw r)
  bias_time_constant: 0.0     # s, [0, 10000]: without contact the residual's slow mean (sensor offset, model error) is tracked and subtracted, frozen during a contact (0: off; 2.0 on a real arm)
  warmup: 0.2                 # s, [0, 60]: after start or a gap: the baseline settles, no contact is declared
  friction:                   # tau_fric in beta (eq. 2); the simulated plant has none
    viscous: null             # N m s/rad, [0, 10000] per joint: viscous friction Fv (null: none)
    coulomb: null             # N m, [0, 10000] per joint: Coulomb friction Fc (null: none)
    smoothing_velocity: 0.01  # rad/s, [1e-06, 10]: width of the Coulomb term's tanh

detector:
  # Threshold per joint and sample: base_threshold + k_model * sigma_model + k_sigma * sigma,
  # sigma the residual's noise predicted from the sensor noise, sigma_model the identified
  # model's error as the residual sees it (detector.model_error; 0 without it).  See README.
  base_threshold: 0.05        # N m, [0, 10000] per joint: allowance for model error (the simulated plant has none; raise it on a real arm)
  model_error: ""             # path or "": contact-identify's model_error.yaml (base-parameter covariance), relative to this file: adds k_model * sigma_model to the threshold; empty: none
  k_model: 3.0                # [0, 100]: multiple of sigma_model (the model error's std per sample) in the allowance
  acceleration_filter: 0.01   # s, [0, 1]: sigma_model's acceleration: qd low-passed with this time constant (first order), then differenced (causal)
  k_sigma: 5.0                # [0.1, 100]: noise multiple
  torque_noise: 0.1           # N m, [0, 100]: joint torque sensor noise (std)
  velocity_noise: 0.001       # rad/s, [0, 10]: velocity noise (std)
  # Release rule (changed in issue 8): a joint is released below the larger of
  # allowance + release_sigma * sigma and release_ratio * threshold; the old rule was
  # release_ratio * threshold alone, which latched a contact for ever when a pose-dependent
  # model error stayed above half the threshold.
  release_sigma: 3.0          # [0, 100]: a joint is released when |r_j| < allowance + release_sigma * sigma (allowance = base_threshold + k_model * sigma_model; must be < k_sigma) ...
  release_ratio: 0.5          # [0, 1]: ... or when |r_j| < release_ratio * threshold, whichever is larger ...
  min_on_samples: 3           # samples, [1, 100000]: ... consecutive samples over threshold to start a contact
  min_off_samples: 50         # samples, [1, 100000]: ... for this many consecutive samples (every joint) to end a contact
  significance: 1.0           # [0.01, 100]: isolation: |r_j| > significance * threshold is significant

pinv:
  rank_tolerance: 0.001       # [1e-12, 1]: singular values < tol * sigma_max of J_i are dropped
  min_force: 0.5              # N, [0, 10000]: below it the line of action is not located
  tie_tolerance: 0.2          # N m, [0, 10000]: among candidate links whose fit is this close to the best, the surface the push meets first, then the most proximal

cpf:
  enabled: true               # true | false: run the contact particle filter
  num_particles: 200          # [1, 100000]: M (eq. 8)
  particles_per_cycle: 25     # [1, 100000]: particles moved and weighed per sample: one iteration = num_particles / particles_per_cycle samples
  balanced_batches: true      # true | false: the same work in every sample of an iteration: the samples that resample and that end the iteration move fewer particles, the others more, and each share mixes the kinds of particles (mode, hypothesis, injected)
  init_std: 0.02              # m, [0, 1]: initial spread around the pseudoinversion point (eq. 7)
  motion_std: 0.002           # m, [0, 1]: random walk per iteration (eq. 9)
  meas_scale: 1.0             # [0.001, 1000]: Sigma_meas = meas_scale^2 (sigma_j^2 + model_error^2) (eq. 10), sigma_j the residual's noise
  model_error: 0.05           # N m, [0, 1000]: model torque error added to the noise in quadrature
  force_prior: 100.0          # N, [0, 1e+06]: std of a zero-mean prior per force component (bounds unobservable directions; 0: none)
  window: 6.0                 # s, [0, 60]: of residual evidence, point fixed on the link, force fixed in base (0: current sample only)
  window_samples: 30          # [1, 1000]: snapshots over the window (independent noise when >> 1/K_O apart)
  steady_interval: 0.05       # s, [0, 10]: a snapshot is taken only while |r(t) - r(t - interval)| ...
  steady_tolerance: 0.05      # [0, 100]: ... <= this * |r(t)| (a ramping force stays out of the window; with force_scale: on r / |r|)
  force_scale: true           # true | false: the window may give each snapshot its own force magnitude (a force that grows and fades), used where that explains it better, charged for the freedom; then published: the live sample's magnitude
  force_free: false           # true | false: the window may solve the force per snapshot with the point shared (a force that turns), used where that explains it better, charged for the freedom (its particles cost O(snapshots))
  force_drift: true           # true | false: the window may let the force change at a constant rate with the point shared (a fingertip held by friction while the hand moves on: its push turns), used where that explains it better, charged for the freedom
  force_lead: 0.03            # s, [0, 0.1]: the published force makes up the residual's lag behind a changing force (about 1/K_O + output_filter): the live residual goes ahead by that lag along its slope over this much of the last residuals (at most 128; 0: no lead, the paper); with force_scale or force_drift
  remeasure_ruled_out: true   # true | false: when the published mode leaves a link the residual has ruled out (a joint beyond it sees the force), the window's per-snapshot magnitudes, measured against that mode, are measured again against the new one; with force_scale
  scale_challenge: true       # true | false: a point drawn over the candidate links (those drift_min_joints joints see) that explains the window with one shared magnitude, within the noise and by e^5 better than the published mode with its per-snapshot magnitudes or one, takes the reference, and the magnitudes are measured again against it (a wrong first point held by the magnitudes measured against it); with force_scale
  mixture_spread: true        # true | false: a mode's spread is at least the RMS distance from its point to the contact under the mixture of the modes on its link (several modes on one link: its point is that uncertain); false: its own (its particles, its cost's curvature)
  force_frame: auto           # base | link | auto: frame in which the window's force is shared: base, link (a hand that follows the link), auto (the better fit at the published mode)
  forgetting: true            # true | false: drop the snapshots that disagree with the recent ones at the published point (a point that moved, a force that turned), with all older ones
  forget_threshold: 3.0       # [0.5, 1000]: misfit per joint (chi-square / n) that marks a snapshot for forgetting
  forget_recent: 0.3          # s, [0, 10]: the recent snapshots (and the live sample) the older ones must agree with ...
  forget_spread: 0.01         # m, [0.0001, 1]: ... where those alone pin the point down this well (Laplace extent; else nothing is forgotten)
  rolling: true               # true | false: the point may roll on the link (a fingertip that keeps its orientation while the link turns under it: the contact moves by its radius times the turn), used where that explains it better, charged for the freedom
  push_only: true             # true | false: the force must push into the surface
  friction_coefficient: 0.0   # [0, 10]: > 0: the force within this friction cone instead
  neighbour_links: true       # true | false: particles on every candidate link, not only the isolated one
  uniform_share: 0.05         # [0, 0.9]: share re-drawn over the candidate surfaces each iteration (uniform_share + hypothesis_share <= 0.9)
  structure_hypotheses: true  # true | false: seed the surface points the concurrent-axes ray meets
  hypothesis_share: 0.15      # [0, 0.5]: share of particles put on such a hypothesis
  mode_preserving: true       # true | false: resample within modes, each keeping a minimum share
  min_mode_share: 0.15        # [0, 0.5]: particles kept by every mode with probability >= keep_probability
  keep_probability: 0.02      # [0, 0.5]: modes below this probability are let go
  cluster_radius: 0.045       # m, [0.0001, 1]: particles within this of a mode's seed join it
  laplace_step: 0.003         # m, [1e-05, 0.1]: finite-difference step of the cost curvature behind each mode's spread
  max_spread: 0.15            # m, [0.001, 10]: cap on a reported spread
  probability_smoothing: 0.1  # s, [0, 100]: time constant of the mode probabilities
  switch_ratio: 1.5           # [1, 100]: the published mode changes only when another is this much more probable
  settle_time: 0.3            # s, [0, 100]: over a contact's first settle_time the smoothing and the switch ratio grow from nothing to their values
  paper_mode: false           # true | false: true: the paper's plain filter, for comparison
  seed: 1                     # [0, 2^64 - 1]: random generator seed (deterministic output)
