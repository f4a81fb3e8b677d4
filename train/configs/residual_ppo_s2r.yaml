# Residual PPO on top of SMC where the model is wrong: randomized_s2r (actuation delay, motor lag,
# Coulomb friction, sensor latency, encoder quantisation drawn per episode).
# - Base: SMC. On the validation seeds 20000-20019 of randomized_s2r it ties PID on settled RMSE
#   and uses the least control energy and chattering of the three; NNASMC's adaptation is the
#   worst there (docs/results/residual-s2r.md).
# - Observation: the env's 15 entries, SMC's action, and the last 4 applied actions and measured
#   entries (4 periods cover the longest delay plus latency of the preset, 2 + 2).
# - Reward: agents.training_reward.TrackingReward (log term at 2 mm); the effort and rate
#   references are SMC's mean squared action and mean absolute action change on those seeds,
#   1.95e4 N^2 m^2 s / (30 s * 4 * 30^2 N^2 m^2) = 0.18 and 1.8 N m / 30 N m = 0.06.
# - Residual authority 0.3 of the torque limit (9 N m), zero-initialised output layer; the
#   exploration noise starts at std exp(-1.5) = 0.22 (2 N m).
name: residual_ppo_s2r
algorithm: ppo
timesteps: 5000000
seed: 0
n_envs: 32
env:
  scenario: randomized_s2r
  duration: 15.0
residual:
  base: smc
  base_options: {}
  scale: 0.3
  observe_base: true
  history: 4
training_reward:
  position_scale: 0.002
  heading_scale: 0.01
  zero_error: 0.1
  effort_weight: 0.1
  effort_reference: 0.18
  rate_weight: 0.1
  rate_reference: 0.06
zero_init: true
normalize: true
hyperparameters:
  learning_rate: 0.0003
  n_steps: 256
  batch_size: 1024
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs:
    net_arch: [128, 128]
    log_std_init: -1.5
evaluation:
  every: 100000
  episodes: 8
  seed: 20000
  env:
    scenario: randomized_s2r
checkpoint:
  every: 100000
  save_replay_buffer: false
