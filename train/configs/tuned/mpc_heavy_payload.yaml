# mpc tuned on heavy_payload by mecanum-tune (40 trials);
# validation metrics of the default and of these options: mpc_heavy_payload.json
angle_weight: 47841.37707289234
disturbance_noise: 2.119024787501053
horizon: 10
outer_ki: 7.604502900816998
outer_kp: 3.425485820788651
speed_noise: 0.012872559477521885
speed_weight: 897.2324407030626
