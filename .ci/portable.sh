#!/usr/bin/env bash
# CI job: the portable build (-DF1OPE_NATIVE=OFF: baseline x86-64 code, the nn kernels' AVX-512 /
# AVX2 / portable variants chosen at run time; what a distributor ships) in its own build dir.
# Runs the packaging tests (install, consumers without -march, the installed CLI from outside the
# source tree), the core and nn units on every kernel path the CPU has, and the IS estimators.
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"
F1OPE_BUILD="${F1OPE_PORTABLE_BUILD:-$F1OPE_ROOT/build-portable}"
F1OPE_CMAKE_ARGS="-DF1OPE_NATIVE=OFF -DF1OPE_BUILD_BENCHMARKS=OFF ${F1OPE_CMAKE_ARGS:-}"
start=$SECONDS
f1ope_build f1ope_cli core_hash_test core_rng_test core_atomic_file_test nn_gemm_test nn_mlp_test nn_adam_test \
  nn_parallel_test nn_loss_test nn_serialize_test ope_is_estimators_test ope_trajectory_batch_test \
  eval_job_cache_test
ctest --test-dir "$F1OPE_BUILD" --output-on-failure --timeout 900 -L '^(packaging|core|nn)$'
ctest --test-dir "$F1OPE_BUILD" --output-on-failure --timeout 900 -R '^(IsEstimators|TrajectoryBatch|JobCache)\.'
# The nn units once more on the lower kernel paths (F1OPE_SIMD caps the run-time choice).
for path in avx2 portable; do
  F1OPE_SIMD=$path ctest --test-dir "$F1OPE_BUILD" --output-on-failure --timeout 900 -L '^nn$'
done
echo "f1ope: portable job took $((SECONDS - start)) s"
