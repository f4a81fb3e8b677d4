# The adaptive residual of train/configs/residual_ppo_adaptive.yaml with one change of channel:
# instead of a shift of the reference in space (2 cm in x and y, 0.02 rad), a shift along its
# course in time, up to 20 ms either way (residual.time_shift), and torques of 0.05 of the limit.
# - Why: what a wrong latency belief costs the tuned MPC is a displacement of (L - L') v along
#   the path (docs/results/residual-adaptive.md); a time shift tau = L' - L removes it at every
#   speed and on curves with one number, where the spatial shift needed the right vector at each
#   point of the path. Its exploration noise (std 0.135 of 20 ms, 2.7 ms) is a quarter of the
#   10 ms steps of the preset's latencies.
# - Mixture, history, reward and budget as residual_ppo_adaptive.yaml, 2M steps.
# What it gives: docs/results/residual-adaptive.md.
name: residual_ppo_adaptive_time
algorithm: ppo
timesteps: 2000000
seed: 0
n_envs: 32
env:
  scenario: randomized_s2r
  duration: 30.0
  initial_offset_range: [0.02, 0.02, 0.01]
mixture:
  - n_envs: 4
    env:
      scenario: randomized
      duration: 30.0
      initial_offset_range: [0.02, 0.02, 0.01]
  - n_envs: 4
    env:
      scenario: randomized_s2r
      duration: 30.0
      initial_offset_range: [0.02, 0.02, 0.01]
      actuator: {delay: 0.0, time_constant: [0.01, 0.05], coulomb_friction: [0.0, 3.0]}
      sensors: {latency: 0.0, encoder_counts: [512.0, 4096.0]}
residual:
  base: mpc
  base_options:
    angle_weight: 1940.4903747469434
    disturbance_noise: 0.4238589198994169
    horizon: 5
    model_coulomb_friction: 1.231953239284135
    model_delay: 0.02
    model_latency: 0.01
    model_time_constant: 0.032522982656071495
    outer_ki: 19.790551399446073
    outer_kp: 3.517282431421335
    speed_noise: 0.3328890846579481
    speed_weight: 368.54324888380995
  scale: 0.05
  observe_base: true
  history: 20
  time_shift: 0.02
training_reward:
  position_scale: 0.001
  heading_scale: 0.005
  zero_error: 0.1
  effort_weight: 0.02
  effort_reference: 0.0130
  rate_weight: 0.0
  rate_reference: 0.0077
zero_init: true
normalize: true
hyperparameters:
  learning_rate: 0.0003
  n_steps: 512
  batch_size: 1024
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs:
    net_arch: [256, 256]
    log_std_init: -2.0
evaluation:
  every: 100000
  episodes: 8
  seed: 20000
  env:
    scenario: randomized_s2r
checkpoint:
  every: 100000
  save_replay_buffer: false
