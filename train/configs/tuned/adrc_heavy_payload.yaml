# adrc tuned on heavy_payload by mecanum-tune (40 trials);
# validation metrics of the default and of these options: adrc_heavy_payload.json
controller_bandwidth: 37.165163519069395
observer_bandwidth: 96.06153788015101
outer_ki: 12.129644328373564
outer_kp: 3.0247058531598063
