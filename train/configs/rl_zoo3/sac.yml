# rl-zoo3 hyperparameters of residual SAC on MecanumTrack-v0, the same run as
# train/configs/residual_sac.yaml (rl-zoo3 does its own evaluation and model selection):
#   python -m rl_zoo3.train --algo sac --env MecanumTrack-v0 --gym-packages mecanum_gym \
#       --conf-file train/configs/rl_zoo3/sac.yml
# Pure SAC (no base controller, as train/configs/sac.yaml): add
#   --hyperparams env_wrapper:None --env-kwargs scenario:"'randomized'" duration:15.0
MecanumTrack-v0:
  n_timesteps: 120000
  policy: 'MlpPolicy'
  env_kwargs:
    scenario: randomized
    duration: 15.0
    reward_effort_weight: 0.5
    reward_rate_weight: 2.0
  env_wrapper:
    - agents.residual.ResidualWrapper:
        base: nnasmc
        scale: 0.2
        observe_base: true
  learning_rate: !!float 3e-4
  buffer_size: 200000
  learning_starts: 5000
  batch_size: 256
  gamma: 0.99
  tau: 0.005
  train_freq: 2
  gradient_steps: 1
  policy_kwargs: "dict(net_arch=[64, 64])"
