# Paper profile of `f1ope_cli benchmark` (issue 8, thesis §5): the full Table 3.4 dataset, all 26
# methods of the thesis and its settings. Jobs are split per target agent (split_targets), so the
# grid spreads finely over machines (`--list-jobs`, `--only`; docs/benchmark.md has the job counts
# and the measured per-job times). Any key can be overridden with `--set key=value`.
#
# Seeds (thesis_code_differences.md §11): Simulation uses `seeds` (5); IS is deterministic given the data, so it runs
# one seed (params.is_seeds; the seed drives the 200-resample bootstrap CI); MB 5 seeds per model
# (params.mb_seeds; the thesis code ran 25); FQE 3 seeds per target, reward and variant
# (params.fqe_seeds), and DR reuses the FQE-DD model of the same (reward, target, seed). The
# *_seeds lists never enter a cache key (each job's own seed does), so adding seeds keeps the
# finished jobs.
#
# params: only the seeds lists. Every other method setting is at its default, the thesis value,
# which lives in the library's option structs (DynamicsTrainOptions §4.1.2, FqeOptions §4.2,
# RolloutOptions §4.1.6, DrOptions Eq. 4.25-4.26); `f1ope_cli methods` and docs/methods.md list
# every setting with its default, and `--set params.KEY=VALUE` overrides one.
methods: [simulation, nm-mse, nm-ll, dm-mse, dm-ll, am, adm, nm-mse5, am5, dm-ll5, adm5, fqe-l2, fqe-dd,
          is, pdis, wis, phwis, hphwis, pdwis-c, pdwis-mean, pdwis-zero, tpdwis,
          dr-is, dr-pdis, dr-wis, dr-tpdwis]
rewards: [progress, checkpoint, lifetime, min_action]
seeds: [0, 1, 2, 3, 4]
target: all
split_targets: true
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
params:
  is_seeds: [0]
  mb_seeds: [0, 1, 2, 3, 4]
  fqe_seeds: [0, 1, 2]
