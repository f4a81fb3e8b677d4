# mpc tuned on paper by mecanum-tune (40 trials);
# validation metrics of the default and of these options: mpc_paper.json
angle_weight: 227322.57062600408
disturbance_noise: 0.7215273316675563
horizon: 10
outer_ki: 8.2574098473557
outer_kp: 4.167449510857563
speed_noise: 0.01295454623401744
speed_weight: 433.7818997541752
