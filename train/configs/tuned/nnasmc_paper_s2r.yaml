# nnasmc tuned on paper_s2r by mecanum-tune (40 trials);
# validation metrics of the default and of these options: nnasmc_paper_s2r.json
Lambda: 5.686820910040061
gamma: 11.64442061705195
lambda1: 4.072043523835379
lambda2: 10.945686377052475
outer_ki: 1.5636626878087043
outer_kp: 3.1993033676590126
sigma: 0.0021168886717726726
switching: unit
width: 1.8520544671741155
