# smc tuned on heavy_payload by mecanum-tune (40 trials);
# validation metrics of the default and of these options: smc_heavy_payload.json
Lambda: 11.306168924675605
boundary_layer: 0.19235600713154946
lambda1: 57.701678610364105
lambda2: 2.448939864073266
outer_ki: 6.034155937812023
outer_kp: 2.7678377569241444
switching: sat
