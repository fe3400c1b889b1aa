// Process-wide stop request: a cluster job that is pre-empted or reaches its time limit gets
// SIGTERM (Slurm's `--signal`, `scancel --signal=TERM`); long trainings poll stop_requested(),
// write a checkpoint and throw Interrupted, so the requeued job resumes from the checkpoint with
// bit-identical results (docs/cluster.md).
#pragma once

#include "f1ope/core/error.hpp"

namespace f1ope {

/// A long computation stopped on request after saving its state (a checkpoint); rerunning it
/// resumes from there. Exit code 75 (EX_TEMPFAIL) in f1ope_cli.
class Interrupted : public Error {
 public:
  using Error::Error;
};

/// Sets the stop flag (async-signal-safe).
void request_stop() noexcept;
/// True once request_stop() ran (or SIGTERM arrived after install_stop_on_sigterm()).
bool stop_requested() noexcept;
/// Clears the flag (tests).
void clear_stop_request() noexcept;
/// SIGTERM sets the stop flag instead of ending the process.
void install_stop_on_sigterm();

}  // namespace f1ope
