# Pure TD3 (no base controller), trained on the randomized scenario (see residual_sac.yaml).
name: td3
algorithm: td3
timesteps: 120000
seed: 0
env:
  scenario: randomized
  duration: 15.0
residual: null
zero_init: false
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
checkpoint:
  every: 25000
  save_replay_buffer: false
