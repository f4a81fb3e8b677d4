# pid tuned on randomized_s2r by mecanum-tune (40 trials);
# validation metrics of the default and of these options: pid_randomized_s2r.json
feedforward: false
kd: 0.0006936853726839899
ki: 13.465528345888915
kp: 2.7778762430543975
outer_ki: 0.5447125499226401
outer_kp: 5.6162880561497195
