# nnasmc tuned on square by mecanum-tune (40 trials);
# validation metrics of the default and of these options: nnasmc_square.json
Lambda: 20.2505625145389
gamma: 12.335324827201372
lambda1: 10.148164883889507
lambda2: 3.3056946160731946
outer_ki: 0.9886409741745474
outer_kp: 8.667086215622856
sigma: 0.017625529562227307
switching: unit
width: 5.64869112480053
