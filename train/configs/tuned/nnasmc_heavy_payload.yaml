# nnasmc tuned on heavy_payload by mecanum-tune (40 trials);
# validation metrics of the default and of these options: nnasmc_heavy_payload.json
Lambda: 10.0
gamma: 50.0
lambda1: 15.0
lambda2: 10.0
outer_ki: 4.0
outer_kp: 4.0
sigma: 0.01
switching: unit
width: 3.0
