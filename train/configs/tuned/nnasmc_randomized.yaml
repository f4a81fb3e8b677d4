# nnasmc tuned on randomized by mecanum-tune (40 trials);
# validation metrics of the default and of these options: nnasmc_randomized.json
Lambda: 3.6605327503648355
boundary_layer: 0.05459651087240352
gamma: 416.28502103596696
lambda1: 19.52154802645288
lambda2: 8.538164858507441
outer_ki: 3.9138167910336685
outer_kp: 2.2953393041073507
sigma: 0.006198161282464275
switching: tanh
width: 1.4083853648622586
