# adrc tuned on square by mecanum-tune (40 trials);
# validation metrics of the default and of these options: adrc_square.json
controller_bandwidth: 20.169290453747177
observer_bandwidth: 146.23323367131465
outer_ki: 0.3404044588484532
outer_kp: 8.432927681768161
