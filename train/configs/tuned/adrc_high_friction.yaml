# adrc tuned on high_friction by mecanum-tune (40 trials);
# validation metrics of the default and of these options: adrc_high_friction.json
controller_bandwidth: 31.879994907386
observer_bandwidth: 64.23840528228529
outer_ki: 6.298281549686929
outer_kp: 2.7660786475041883
