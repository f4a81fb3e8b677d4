# mpc tuned on nominal by mecanum-tune (40 trials);
# validation metrics of the default and of these options: mpc_nominal.json
angle_weight: 12753.97980285036
disturbance_noise: 2.2804572947163804
horizon: 5
outer_ki: 6.463717758895676
outer_kp: 2.591268772252186
speed_noise: 0.02018755427156292
speed_weight: 70.45417606937252
