// Start states for a policy that was never driven (issue 19): OPE asks how a new policy would
// drive, so its starts cannot come from its own evaluation runs. A start set is a dataset whose
// trajectories are single rows — the observation (scans, pose, velocities, previous command) a
// trajectory of the behaviour data began with — one set per target policy, so every estimator
// that starts from an agent's evaluation trajectories (IS start groups §4.3.6, MB rollouts
// §4.1.3, FQE's initial states Eq. 2.6, DR, Simulation) starts from these instead.
//   behaviour: the start of every training trajectory (480 in Table 3.4);
//   track:     one per start point of the track (§3.3) that the behaviour data began a trajectory
//              at: the first training trajectory begun there (a start point no trajectory began at
//              has no logged observation and is left out);
//   eval:      the target's own evaluation trajectories (the thesis's protocol; not built here).
#pragma once

#include <string>
#include <vector>

#include "f1ope/data/dataset.hpp"

namespace f1ope::data {

enum class StartSet { kEval, kBehaviour, kTrack };

/// "eval" | "behaviour" | "track".
const char* start_set_name(StartSet s);
/// Parses a start-set name; ConfigError data.E1760 naming the accepted values otherwise.
StartSet parse_start_set(const std::string& name);

/// The start-set dataset of `targets` (canonical policy names or YAML specs, each becomes an
/// eval-role agent of the result with its own copy of every start row) from the behaviour data.
/// The metadata (world, map, collection) is the behaviour data's with split "starts:<set>";
/// rewards are zero (a start set has no returns). ConfigError data.E1761 for kEval (use the eval
/// dataset) or an empty target list; EstimationError data.E1762 if the behaviour data has no
/// trajectory.
Dataset start_states_dataset(const Dataset& behaviour, const std::vector<std::string>& targets, StartSet set);

}  // namespace f1ope::data
