# Residual PPO on top of NNASMC, trained on the randomized scenario with the reward of
# residual_sac.yaml (see there why the effort and rate penalties are heavier).
# Four envs, normalised observations; log_std_init -1 starts the residual's exploration noise at
# std 0.37, about 2 N m after the 0.2 scale.
name: residual_ppo
algorithm: ppo
timesteps: 400000
seed: 0
n_envs: 4
env:
  scenario: randomized
  duration: 15.0
  reward_effort_weight: 0.5
  reward_rate_weight: 2.0
residual:
  base: nnasmc
  base_options: {}
  scale: 0.2
  observe_base: true
zero_init: true
normalize: true
hyperparameters:
  learning_rate: 0.0003
  n_steps: 1024
  batch_size: 256
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs:
    net_arch: [64, 64]
    log_std_init: -1.0
evaluation:
  every: 20000
  episodes: 8
  seed: 20000
  env:
    scenario: randomized
checkpoint:
  every: 50000
  save_replay_buffer: false
