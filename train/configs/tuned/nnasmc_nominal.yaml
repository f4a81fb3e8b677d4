# nnasmc tuned on nominal by mecanum-tune (40 trials);
# validation metrics of the default and of these options: nnasmc_nominal.json
Lambda: 3.104840738424511
boundary_layer: 0.4442578923364995
gamma: 32.60713243425963
lambda1: 4.796002667030717
lambda2: 8.37443924332998
outer_ki: 14.963253167500978
outer_kp: 5.788798217460026
sigma: 0.0019674835213755897
switching: tanh
width: 3.112310094849028
