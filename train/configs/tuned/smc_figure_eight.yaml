# smc tuned on figure_eight by mecanum-tune (40 trials);
# validation metrics of the default and of these options: smc_figure_eight.json
Lambda: 37.76892757697112
boundary_layer: 0.29325931686352147
lambda1: 13.815748251372186
lambda2: 39.108114254223565
outer_ki: 11.392272439374743
outer_kp: 10.168588787458175
switching: sat
