# pid tuned on nominal by mecanum-tune (40 trials);
# validation metrics of the default and of these options: pid_nominal.json
feedforward: false
kd: 0.03809099602865684
ki: 88.8280374314725
kp: 3.9782150294737533
outer_ki: 16.606682660809533
outer_kp: 2.930951415591294
