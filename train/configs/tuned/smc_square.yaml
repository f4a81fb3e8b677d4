# smc tuned on square by mecanum-tune (40 trials);
# validation metrics of the default and of these options: smc_square.json
Lambda: 3.978977124350359
lambda1: 22.734221327700727
lambda2: 1.7416751167783615
outer_ki: 1.5140581278470324
outer_kp: 10.731505447379947
switching: unit
