# nnasmc tuned on randomized_s2r by mecanum-tune (40 trials);
# validation metrics of the default and of these options: nnasmc_randomized_s2r.json
Lambda: 3.38216500789406
gamma: 11.010891329531
lambda1: 14.184150360080382
lambda2: 4.315331195714221
outer_ki: 2.9675589852658764
outer_kp: 2.6438110371915875
sigma: 0.007544638116894802
switching: unit
width: 1.7708787572061537
