# Residual SAC on top of NNASMC, trained on the randomized scenario.
# Episodes are shortened to 15 s (1500 steps) for more episodes per budget; the periodic
# evaluation runs whole 30 s episodes on seeds 20000-20007 (model selection only).
# Reward: NNASMC already tracks to about 0.5 mm once settled, so the default reward hardly
# depends on the residual, and a residual trained on it drifts into offsets that NNASMC cancels
# (nearly doubling the control energy) and into copies of NNASMC's switching (nearly doubling
# the chattering, 40k-60k-step pilots).
# The residual is trained with heavier effort and rate penalties (c_u = 0.5, c_du = 2) instead;
# the base action is observed, so that the residual can counter the switching.
name: residual_sac
algorithm: sac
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
  learning_rate: 0.0003
  buffer_size: 200000
  learning_starts: 5000
  batch_size: 256
  gamma: 0.99
  tau: 0.005
  train_freq: 2
  gradient_steps: 1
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
