# pid tuned on paper_s2r by mecanum-tune (40 trials);
# validation metrics of the default and of these options: pid_paper_s2r.json
feedforward: false
kd: 0.010460542888682466
ki: 20.707052611756854
kp: 1.7333518347812131
outer_ki: 0.965495055877082
outer_kp: 2.0253051121804426
