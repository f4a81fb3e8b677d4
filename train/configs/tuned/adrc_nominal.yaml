# adrc tuned on nominal by mecanum-tune (40 trials);
# validation metrics of the default and of these options: adrc_nominal.json
controller_bandwidth: 4.4387107745526375
observer_bandwidth: 26.324999771717923
outer_ki: 12.327615213023732
outer_kp: 4.045492891009113
