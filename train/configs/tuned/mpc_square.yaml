# mpc tuned on square by mecanum-tune (40 trials);
# validation metrics of the default and of these options: mpc_square.json
angle_weight: 85805.71224113638
disturbance_noise: 0.485286105430965
horizon: 10
outer_ki: 0.8256980383550195
outer_kp: 10.602892848833818
speed_noise: 0.03630084747208872
speed_weight: 140.66015792068617
