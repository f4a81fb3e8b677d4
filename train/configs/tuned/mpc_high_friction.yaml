# mpc tuned on high_friction by mecanum-tune (40 trials);
# validation metrics of the default and of these options: mpc_high_friction.json
angle_weight: 86082.32062133863
disturbance_noise: 8.029254071566207
horizon: 20
outer_ki: 7.016464381388236
outer_kp: 3.0325234551246845
speed_noise: 0.09894866474117589
speed_weight: 779.3283647398939
