# nnasmc tuned on high_friction by mecanum-tune (40 trials);
# validation metrics of the default and of these options: nnasmc_high_friction.json
Lambda: 27.873750426238356
gamma: 86.73709913953272
lambda1: 12.279775409197194
lambda2: 11.130932330026669
outer_ki: 8.42820725774856
outer_kp: 3.2973229131833066
sigma: 0.04586109421274613
switching: unit
width: 3.5357050224719297
