#!/usr/bin/env bash
# CI job: an AddressSanitizer + UndefinedBehaviorSanitizer build (-DF1OPE_SANITIZE=ON) in its own
# build dir, running the tests labelled bad_input (tests/CMakeLists.txt: the parsers' and the CLI's
# bad-input cases). Any sanitizer report fails the job.
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
F1OPE_BUILD="${F1OPE_SANITIZE_BUILD:-$F1OPE_ROOT/build-sanitize}"
F1OPE_CMAKE_ARGS="-DF1OPE_SANITIZE=ON -DF1OPE_BUILD_BENCHMARKS=OFF -DF1OPE_INSTALL=OFF ${F1OPE_CMAKE_ARGS:-}"
start=$SECONDS
# The test executables that hold bad_input tests (parsers, file formats, the CLI).
f1ope_build f1ope_cli data_hdf5_io_test data_dataset_test data_dataset_map_test data_ground_truth_test \
  data_rewards_test sim_world_config_test agents_agent_spec_test map_map_io_test nn_serialize_test \
  ope_trajectory_batch_test ope_is_estimators_test eval_benchmark_test eval_metrics_test cli_benchmark_test \
  cli_dataset_test cli_estimate_test cli_map_test cli_map_scan_test cli_score_test cli_rollout_test \
  cli_train_dynamics_test cli_train_fqe_test cli_estimate_mb_test
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=0:exitcode=23"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1:exitcode=24"
ctest --test-dir "$F1OPE_BUILD" --output-on-failure --timeout 1800 -j "$(nproc)" -L '^bad_input$'
echo "f1ope: sanitizer job took $((SECONDS - start)) s"
