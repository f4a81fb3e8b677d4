# pid tuned on high_friction by mecanum-tune (40 trials);
# validation metrics of the default and of these options: pid_high_friction.json
feedforward: false
kd: 0.0011955108918834164
ki: 49.11613056947441
kp: 4.672004679009377
outer_ki: 8.989794513766606
outer_kp: 3.1500141976430593
