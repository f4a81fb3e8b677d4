# smc tuned on paper by mecanum-tune (40 trials);
# validation metrics of the default and of these options: smc_paper.json
Lambda: 28.89871447222707
boundary_layer: 0.18816212324193898
lambda1: 24.6138487588933
lambda2: 15.66383231950353
outer_ki: 4.087181687716246
outer_kp: 3.402882737032652
switching: sat
