# Quick profile of `f1ope_cli benchmark` (issue 8): the method x reward grid on the full
# Table 3.4 dataset with reduced seeds (and, once MB/FQE/DR are registered, reduced training
# steps) so the whole run fits in minutes on 2 cores. Any key can be overridden with
# `--set key=value` (lists comma-separated, e.g. --set seeds=0,1,2).
methods: [is, pdis, wis, phwis, hphwis, pdwis-c, pdwis-mean, pdwis-zero, tpdwis]
rewards: [progress, checkpoint, lifetime, min_action]
seeds: [0]
target: all
gamma: 0.99
variant: equations
radius: 1.0
min_group: 5
group_fallback: error
t_start: 15
bootstrap: 0
world: worlds/real.yaml
map: maps/lab_circuit/lab_circuit.yaml
dataset_seed: 0
dataset_scale: 1.0
