# nnasmc tuned on randomized_s2r by mecanum-tune (40 trials);
# validation metrics of the default and of these options: nnasmc_randomized_s2r.json
Lambda: 3.3359743760427856
gamma: 20.906455423067342
lambda1: 10.40756237569883
lambda2: 13.641126630950417
outer_ki: 3.933707042906998
outer_kp: 1.6693763859123139
sigma: 0.0019145198910796963
switching: unit
width: 1.0451053116251914
