# adrc tuned on randomized_s2r by mecanum-tune (40 trials);
# validation metrics of the default and of these options: adrc_randomized_s2r.json
controller_bandwidth: 4.421099996706585
model_coulomb_friction: 1.2741611683917957
model_delay: 0.02
model_latency: 0.01
model_time_constant: 0.030944106216548542
observer_bandwidth: 22.401024473916397
outer_ki: 1.1014134540223202
outer_kp: 2.2567407583958126
