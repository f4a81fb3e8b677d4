# adrc tuned on randomized_s2r by mecanum-tune (40 trials);
# validation metrics of the default and of these options: adrc_randomized_s2r.json
controller_bandwidth: 8.782957478511062
model_coulomb_friction: 1.3322432502276174
model_delay: 0.02
model_latency: 0.01
model_time_constant: 0.031626546471834285
observer_bandwidth: 33.151160499357054
outer_ki: 0.6183453910424516
outer_kp: 8.690259318708916
