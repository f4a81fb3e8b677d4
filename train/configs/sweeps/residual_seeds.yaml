# Residual PPO and residual SAC on NNASMC, five training seeds each, scored on the held-out test
# seeds of randomized against the scripted best of family of randomized (mecanum-tune).
name: residual_seeds
configs: [../residual_ppo.yaml, ../residual_sac.yaml]
seeds: [0, 1, 2, 3, 4]
overrides: {}
test:
  scenarios: [randomized]
  seeds: 10000-10099
baseline: best:randomized
metric: settled_rmse
resources: {cpu: 1}
