# smc tuned on randomized_s2r by mecanum-tune (40 trials);
# validation metrics of the default and of these options: smc_randomized_s2r.json
Lambda: 12.739739551599703
lambda1: 5.025342738055857
lambda2: 2.3844960197360257
model_coulomb_friction: 2.4338276790368276
model_delay: 0.0
model_latency: 0.0
model_time_constant: 0.007286674327907993
outer_ki: 9.581170712860201
outer_kp: 2.30021915598472
switching: unit
