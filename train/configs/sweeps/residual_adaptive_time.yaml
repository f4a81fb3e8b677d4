# The adaptive residual with a time-shift channel (train/configs/residual_ppo_adaptive_time.yaml,
# otherwise as residual_ppo_adaptive.yaml: PPO on the tuned MPC of
# randomized_s2r, 0.2 s of history, trained on a mixture of plants with and without the effects),
# five training seeds, scored on the held-out test seeds of randomized_s2r against the tuned MPC
# (best:randomized_s2r, the best of family there and the residual's base), the comparator of
# docs/results/residual-adaptive.md.
name: residual_adaptive_time
configs: [../residual_ppo_adaptive_time.yaml]
seeds: [0, 1, 2, 3, 4]
overrides: {}
test:
  scenarios: [randomized_s2r]
  seeds: 10000-10099
baseline: best:randomized_s2r
metric: settled_rmse
resources: {cpu: 1}
