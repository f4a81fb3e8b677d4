# Residual PPO with a reference shift on the tuned SMC of randomized_s2r, five training seeds,
# scored on the held-out test seeds of randomized_s2r against that tuned SMC (smc:tuned, the best of
# family among the paper's three there), the comparator of docs/results/residual-s2r.md.
name: residual_s2r_shift
configs: [../residual_ppo_s2r_shift.yaml]
seeds: [0, 1, 2, 3, 4]
overrides: {}
test:
  scenarios: [randomized_s2r]
  seeds: 10000-10099
baseline: smc:tuned
metric: settled_rmse
resources: {cpu: 1}
