# smc tuned on randomized_s2r by mecanum-tune (40 trials);
# validation metrics of the default and of these options: smc_randomized_s2r.json
Lambda: 9.47477142398106
lambda1: 6.187615883853856
lambda2: 18.674038976067116
model_coulomb_friction: 0.6211345000810362
model_delay: 0.0
model_latency: 0.01
model_time_constant: 0.02917752136654814
outer_ki: 3.357639848469057
outer_kp: 4.192656248286194
switching: unit
