# adrc tuned on paper by mecanum-tune (40 trials);
# validation metrics of the default and of these options: adrc_paper.json
controller_bandwidth: 38.0783686021593
observer_bandwidth: 142.08301082307273
outer_ki: 7.956741372758242
outer_kp: 3.9160538059612313
