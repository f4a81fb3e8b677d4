# smc tuned on nominal by mecanum-tune (40 trials);
# validation metrics of the default and of these options: smc_nominal.json
Lambda: 12.130984057623943
boundary_layer: 0.033627966673465626
lambda1: 4.511099451898402
lambda2: 1.7107424578939405
outer_ki: 4.168958461494501
outer_kp: 3.695237785303034
switching: tanh
