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
# params (method settings; a prefixed key enters only the cache keys of its family):
#   mb_steps / mb_batch / mb_lr / mb_weight_decay / mb_hidden: dynamics-model training, Adam with
#     L2 weight decay (§4.1.2: 10 000 steps, batch 256, lr 1e-3, wd 1e-4, 4 x 256);
#   rollout_horizon / rollout_batch: MB and Simulation rollouts (§4.1.6: 250 steps; 256 per chunk);
#   rollout_world: world YAML whose lidar and Eq. 3.5 cone the MB rollouts use (default `world`);
#   sim_world: world of the Simulation baseline ("" = the built-in sim world = worlds/sim.yaml);
#   fqe_steps / fqe_batch / fqe_lr / fqe_weight_decay / fqe_hidden / fqe_tau: FQE training, AdamW
#     (§4.2: 200 000 steps, batch 256, lr 1e-4, wd 1e-5, 4 x 256, Polyak tau 0.005);
#   fqe_features: Q-network input, table-4.2 (default: Table 4.2 state + t/250, normalised absolute
#     action, §4.2.2) | thesis-code (the thesis code's 10-dim state and raw delta, docs/ope_mb_fqe.md);
#   fqe_n_actions: actions per start in the estimate (Eq. 2.6, 20);
#   fqe_checkpoint_every: FQE checkpoint period (runtime only; a killed training resumes from it);
#   dr_n_next_actions / dr_n_initial_actions / dr_mask_next_value: DR (Eq. 4.25-4.26: 5, 20, true).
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
  mb_steps: 10000
  mb_batch: 256
  mb_lr: 1.0e-3
  mb_weight_decay: 1.0e-4
  mb_hidden: [256, 256, 256, 256]
  rollout_horizon: 250
  rollout_batch: 256
  fqe_seeds: [0, 1, 2]
  fqe_steps: 200000
  fqe_batch: 256
  fqe_lr: 1.0e-4
  fqe_weight_decay: 1.0e-5
  fqe_hidden: [256, 256, 256, 256]
  fqe_tau: 0.005
  fqe_n_actions: 20
  fqe_checkpoint_every: 10000
  dr_n_next_actions: 5
  dr_n_initial_actions: 20
  dr_mask_next_value: true
