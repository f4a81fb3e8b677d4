# smc tuned on randomized by mecanum-tune (40 trials);
# validation metrics of the default and of these options: smc_randomized.json
Lambda: 10.0
lambda1: 15.0
lambda2: 10.0
outer_ki: 4.0
outer_kp: 4.0
switching: unit
