#include "f1ope/ope/mb/transitions.hpp"

#include <cmath>
#include <string>

#include "f1ope/core/error.hpp"

namespace f1ope::ope::mb {

void observation_state(const sim::ObservationBatch& obs, Eigen::Index row, float* out) {
  const double th = obs.theta[row];
  out[kX] = static_cast<float>(obs.x[row]);
  out[kY] = static_cast<float>(obs.y[row]);
  out[kSin] = static_cast<float>(std::sin(th));
  out[kCos] = static_cast<float>(std::cos(th));
  out[kVx] = static_cast<float>(obs.vx[row]);
  out[kVy] = static_cast<float>(obs.vy[row]);
  out[kOmega] = static_cast<float>(obs.omega[row]);
}

void dataset_state(const data::Dataset& ds, Eigen::Index row, float* out) { observation_state(ds.obs, row, out); }

Transitions transitions_from_dataset(const data::Dataset& ds) {
  std::string err;
  if (!ds.validate(&err)) F1OPE_THROW(ShapeError, "ope.E130", "transitions_from_dataset: invalid dataset: ", err);
  Eigen::Index n = 0;
  for (const auto& tr : ds.trajectories) n += tr.length - 1;
  if (n <= 0)
    F1OPE_THROW(EstimationError, "ope.E131", "transitions_from_dataset: no trajectory has two rows (",
                ds.num_trajectories(), " trajectories, ", ds.num_rows(), " rows)");
  Transitions out;
  out.states.resize(kStateDim, n);
  out.actions.resize(kActionDim, n);
  out.next_states.resize(kStateDim, n);
  Eigen::Index k = 0;
  for (const auto& tr : ds.trajectories) {
    for (Eigen::Index r = tr.start; r + 1 < tr.end_row(); ++r, ++k) {
      dataset_state(ds, r, out.states.col(k).data());
      dataset_state(ds, r + 1, out.next_states.col(k).data());
      out.actions(0, k) = static_cast<float>(ds.obs.prev_steer[r + 1]);
      out.actions(1, k) = static_cast<float>(ds.obs.prev_speed[r + 1]);
    }
  }
  return out;
}

}  // namespace f1ope::ope::mb
