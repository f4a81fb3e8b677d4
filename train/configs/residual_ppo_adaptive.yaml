# Residual PPO on the tuned MPC of randomized_s2r (train/configs/tuned/mpc_randomized_s2r.yaml,
# mecanum-tune's best of family there; its options are copied below), trained on a mixture of
# plants with and without the real-robot effects, reading 0.2 s of history to tell them apart.
# - Why: the tuned MPC believes in one delay and one latency (20 and 10 ms); where the episode's
#   latency is 0 or 20 ms it settles at about 2.2 mm, where it is the believed 10 ms at 1.3 mm,
#   and with beliefs equal to the episode's it would settle 37 % closer on average
#   (docs/results/comparators.md). The measurements respond to the commands through the whole
#   loop, so the history of applied torques and measured wheel speeds shows the loop's total delay.
# - Channels: torques added to the MPC's (0.1 of the torque limit) and a shift of the reference
#   the MPC tracks (up to 2 cm and 0.02 rad), which moves where it settles under a wrong latency
#   belief.
# - History: 20 steps (0.2 s) of applied actions and measured entries.
# - Mixture: 24 envs on randomized_s2r, 4 on randomized (no effects), 4 on randomized_s2r with
#   no delay and no latency (lag, dry friction and encoders as drawn); all in the settled regime
#   (2 cm / 1 cm initial offsets).
# - Reward: as residual_ppo_s2r_shift.yaml, the effort reference the tuned MPC's mean squared
#   action on its validation seeds, 1408 N^2 m^2 s / (30 s * 4 * 30^2 N^2 m^2) = 0.0130.
# What it gives: docs/results/residual-adaptive.md.
name: residual_ppo_adaptive
algorithm: ppo
timesteps: 3000000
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
  scale: 0.1
  observe_base: true
  history: 20
  reference_shift: 0.02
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
