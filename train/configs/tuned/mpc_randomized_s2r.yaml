# mpc tuned on randomized_s2r by mecanum-tune (40 trials);
# validation metrics of the default and of these options: mpc_randomized_s2r.json
angle_weight: 2326.57303773565
disturbance_noise: 2.933685162605509
horizon: 5
model_coulomb_friction: 1.160186531163525
model_delay: 0.01
model_latency: 0.01
model_time_constant: 0.040190221470546454
outer_ki: 10.883250010015097
outer_kp: 3.791049707538628
speed_noise: 0.34829038210499835
speed_weight: 75.42928671087998
