# smc tuned on paper_s2r by mecanum-tune (40 trials);
# validation metrics of the default and of these options: smc_paper_s2r.json
Lambda: 13.923425005346868
boundary_layer: 0.1197823559085228
lambda1: 8.075712674971411
lambda2: 2.7663542018168137
outer_ki: 13.609970515029532
outer_kp: 1.919632252099706
switching: sat
