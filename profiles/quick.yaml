# Quick profile of `f1ope_cli benchmark` (issue 8): all 26 thesis methods x 4 rewards on the full
# Table 3.4 dataset, one seed, with reduced model trainings so that the README's main command
# (`bash .ci/main`: dataset build + this profile with --jobs 2) finishes in a few minutes on 2
# cores (measured figures: docs/benchmark.md). Models are trained inside the grid and cached under
# <out>/models (shared by rewards / targets / methods). Any key can be overridden with
# `--set key=value` (lists comma-separated, e.g. --set seeds=0,1,2).
#
# Reductions against the paper defaults (every other setting is at its default; `f1ope_cli
# methods` and docs/methods.md list every setting with its default):
#   dynamics models: 1 000 steps (paper 10 000) of 2 x 128 MLPs (paper 4 x 256), batch 256,
#     Adam lr 1e-3, wd 1e-4, one seed (paper 5);
#   FQE: 2 000 steps (paper 200 000) of 2 x 64 MLPs (paper 4 x 256), batch 256, AdamW lr 1e-4,
#     wd 1e-5, one seed (paper 3);
#   rollouts, DR and IS settings as in the paper (IS without bootstrap CIs).
methods: [simulation, nm-mse, nm-ll, dm-mse, dm-ll, am, adm, nm-mse5, am5, dm-ll5, adm5, fqe-l2, fqe-dd,
          is, pdis, wis, phwis, hphwis, pdwis-c, pdwis-mean, pdwis-zero, tpdwis,
          dr-is, dr-pdis, dr-wis, dr-tpdwis]
rewards: [progress, checkpoint, lifetime, min_action]
seeds: [0]
target: all
split_targets: false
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
params:
  mb_steps: 1000
  mb_hidden: [128, 128]
  fqe_steps: 2000
  fqe_hidden: [64, 64]
