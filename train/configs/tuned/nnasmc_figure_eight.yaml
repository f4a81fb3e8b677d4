# nnasmc tuned on figure_eight by mecanum-tune (40 trials);
# validation metrics of the default and of these options: nnasmc_figure_eight.json
Lambda: 16.280559558091817
boundary_layer: 0.1961942894858405
gamma: 393.5836083311812
lambda1: 26.498692532589825
lambda2: 28.214846019594347
outer_ki: 11.905604347149955
outer_kp: 6.647765834681732
sigma: 0.007648073091750182
switching: tanh
width: 7.8373894966989095
