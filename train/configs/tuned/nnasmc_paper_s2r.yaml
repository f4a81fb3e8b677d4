# nnasmc tuned on paper_s2r by mecanum-tune (40 trials);
# validation metrics of the default and of these options: nnasmc_paper_s2r.json
Lambda: 3.5559829995298204
gamma: 20.88486862702202
lambda1: 6.838624433605568
lambda2: 8.347288580061544
outer_ki: 1.2187297888536741
outer_kp: 8.009431259040383
sigma: 0.0013610200550531648
switching: unit
width: 1.600479962273165
