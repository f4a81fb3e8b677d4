# adrc tuned on randomized by mecanum-tune (40 trials);
# validation metrics of the default and of these options: adrc_randomized.json
controller_bandwidth: 18.526607545932336
observer_bandwidth: 171.54460146549553
outer_ki: 4.611206045082017
outer_kp: 2.0560636205725435
