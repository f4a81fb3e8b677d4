# mpc tuned on randomized by mecanum-tune (40 trials);
# validation metrics of the default and of these options: mpc_randomized.json
angle_weight: 8687.242167165998
disturbance_noise: 1.9171431078002017
horizon: 10
outer_ki: 4.152851420544135
outer_kp: 2.5857595324217857
speed_noise: 0.016027947684122947
speed_weight: 428.6424876226654
