# Paper profile of `f1ope_cli benchmark` (issue 8, thesis §5): the full Table 3.4 dataset and
# the thesis's settings. The IS estimators are deterministic given the data; the seeds seed the
# bootstrap CIs here and the model trainings of the MB/FQE/DR methods once they are registered
# (MB: 5 seeds per model, DECISIONS.md; FQE: 3 seeds).
methods: [is, pdis, wis, phwis, hphwis, pdwis-c, pdwis-mean, pdwis-zero, tpdwis]
rewards: [progress, checkpoint, lifetime, min_action]
seeds: [0, 1, 2, 3, 4]
target: all
gamma: 0.99
variant: equations
radius: 1.0
min_group: 5
group_fallback: error
t_start: 15
bootstrap: 200
world: worlds/real.yaml
map: maps/lab_circuit/lab_circuit.yaml
dataset_seed: 0
dataset_scale: 1.0
