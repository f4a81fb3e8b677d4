# nnasmc tuned on paper by mecanum-tune (40 trials);
# validation metrics of the default and of these options: nnasmc_paper.json
Lambda: 34.67365064731016
boundary_layer: 0.8951825726049558
gamma: 161.98822742365724
lambda1: 9.012036268272443
lambda2: 47.33047218320489
outer_ki: 5.6887177689719755
outer_kp: 4.069879832019477
sigma: 0.012175042968413338
switching: sat
width: 5.362810690830156
