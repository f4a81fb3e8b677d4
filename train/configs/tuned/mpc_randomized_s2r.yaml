# mpc tuned on randomized_s2r by mecanum-tune (40 trials);
# validation metrics of the default and of these options: mpc_randomized_s2r.json
angle_weight: 1940.4903747469434
disturbance_noise: 0.4238589198994169
horizon: 5
model_coulomb_friction: 1.231953239284135
model_delay: 0.02
model_latency: 0.01
model_time_constant: 0.032522982656071495
outer_ki: 19.790551399446073
outer_kp: 3.517282431421335
speed_noise: 0.3328890846579481
speed_weight: 368.54324888380995
