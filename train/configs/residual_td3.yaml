# Residual TD3 on top of NNASMC, trained on the randomized scenario with the reward of
# residual_sac.yaml (see there why the effort and rate penalties are heavier).
name: residual_td3
algorithm: td3
timesteps: 120000
seed: 0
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
normalize: false
hyperparameters:
  learning_rate: 0.001
  buffer_size: 200000
  learning_starts: 5000
  batch_size: 256
  gamma: 0.99
  train_freq: 2
  gradient_steps: 1
  action_noise: 0.1
  policy_kwargs:
    net_arch: [64, 64]
evaluation:
  every: 10000
  episodes: 8
  seed: 20000
  env:
    scenario: randomized
checkpoint:
  every: 25000
  save_replay_buffer: false
