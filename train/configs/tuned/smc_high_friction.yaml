# smc tuned on high_friction by mecanum-tune (40 trials);
# validation metrics of the default and of these options: smc_high_friction.json
Lambda: 11.997292418855771
lambda1: 21.308903419924523
lambda2: 19.47321125088025
outer_ki: 1.969797287560501
outer_kp: 3.1789798461361953
switching: unit
