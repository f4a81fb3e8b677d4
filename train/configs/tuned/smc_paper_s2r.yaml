# smc tuned on paper_s2r by mecanum-tune (40 trials);
# validation metrics of the default and of these options: smc_paper_s2r.json
Lambda: 6.632084443438725
boundary_layer: 0.5105860988586568
lambda1: 16.92617831184431
lambda2: 1.1081758465234561
outer_ki: 18.337260094862483
outer_kp: 3.0044323971815152
switching: sat
