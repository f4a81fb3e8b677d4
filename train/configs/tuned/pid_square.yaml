# pid tuned on square by mecanum-tune (40 trials);
# validation metrics of the default and of these options: pid_square.json
feedforward: false
kd: 0.014090495877508344
ki: 77.52717634162532
kp: 4.767595226681679
outer_ki: 0.3101106598166058
outer_kp: 3.454365756337367
