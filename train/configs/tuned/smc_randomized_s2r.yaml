# smc tuned on randomized_s2r by mecanum-tune (40 trials);
# validation metrics of the default and of these options: smc_randomized_s2r.json
Lambda: 3.798863479438713
boundary_layer: 0.015678197042024892
lambda1: 9.815385774469336
lambda2: 5.489976854166021
outer_ki: 11.331654726418165
outer_kp: 4.000645430995638
switching: sat
