# Residual PPO on top of the tuned SMC of randomized_s2r (train/configs/tuned/smc_randomized_s2r.yaml,
# mecanum-tune's best of family there; its options are copied below), trained on randomized_s2r.
# - Reward: agents.training_reward.TrackingReward with a 1 mm log scale; the effort reference is
#   the tuned SMC's mean squared action on its validation seeds, 1695 N^2 m^2 s /
#   (30 s * 4 * 30^2 N^2 m^2) = 0.0157, at a small weight; no rate term (under exploration noise it
#   dominated the reward and the agent learnt to cut chattering at the cost of tracking).
# - Training episodes: 30 s with a 2 cm / 1 cm initial offset range instead of 30 cm / 0.2 rad,
#   so that the reward is about the settled regime the comparison is on; the evaluation keeps the
#   preset's offsets.
# - Exploration noise std exp(-2.5) = 0.08 (0.7 N m after the 0.3 scale), rollouts of 512 steps
#   per env.
# What it gives: docs/results/residual-s2r.md.
name: residual_ppo_s2r_tuned
algorithm: ppo
timesteps: 5000000
seed: 0
n_envs: 32
env:
  scenario: randomized_s2r
  duration: 30.0
  initial_offset_range: [0.02, 0.02, 0.01]
residual:
  base: smc
  base_options:
    Lambda: 3.798863479438713
    boundary_layer: 0.015678197042024892
    lambda1: 9.815385774469336
    lambda2: 5.489976854166021
    outer_ki: 11.331654726418165
    outer_kp: 4.000645430995638
    switching: sat
  scale: 0.3
  observe_base: true
  history: 4
training_reward:
  position_scale: 0.001
  heading_scale: 0.005
  zero_error: 0.1
  effort_weight: 0.02
  effort_reference: 0.0157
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
    net_arch: [128, 128]
    log_std_init: -2.5
evaluation:
  every: 100000
  episodes: 8
  seed: 20000
  env:
    scenario: randomized_s2r
checkpoint:
  every: 100000
  save_replay_buffer: false
