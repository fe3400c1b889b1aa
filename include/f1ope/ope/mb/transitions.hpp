// Training transitions of the dynamics models (thesis §4.1.3, Table 4.2) from a logged dataset.
#pragma once

#include "f1ope/data/dataset.hpp"
#include "f1ope/ope/mb/dynamics_model.hpp"
#include "f1ope/sim/observation.hpp"

namespace f1ope::ope::mb {

/// Writes the state (Table 4.2 order) of observation `row` into `out` (7 entries): [x, y,
/// sin theta, cos theta, vx, vy, omega].
void observation_state(const sim::ObservationBatch& obs, Eigen::Index row, float* out);
/// observation_state of dataset row `row`.
void dataset_state(const data::Dataset& ds, Eigen::Index row, float* out);

/// One transition per pair of consecutive rows (t, t+1) of every trajectory, in row order:
///   states.col(k)      = state of row t,
///   actions.col(k)     = (prev_steer, prev_speed) of row t+1, i.e. the absolute command issued at
///                        t as the car saw it on the next step (the applied, clipped command),
///   next_states.col(k) = state of row t+1.
/// The last row of each trajectory has no successor and is skipped (the thesis code pairs it with
/// itself, a self-loop artifact that teaches the model a standstill; f1ope drops it). A dataset
/// with N rows and M trajectories gives N - M transitions. Throws ShapeError (ope.E130) if the
/// dataset fails validation, EstimationError (ope.E131) if no trajectory has two rows.
Transitions transitions_from_dataset(const data::Dataset& ds);

}  // namespace f1ope::ope::mb
