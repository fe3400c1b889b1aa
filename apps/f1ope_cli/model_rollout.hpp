// `rollout --model` (cmd_rollout_model.cpp): model-based rollouts of one target agent compared
// with its recorded evaluation paths; cmd_rollout.cpp parses the flags and calls it.
#pragma once

#include <string>

namespace f1ope::cli {

struct ModelRolloutArgs {
  std::string model, eval, map, agent, out, png;
  std::string world;  ///< optional: lidar beams and Eq. 3.5 cone of this world (else the sim defaults)
  unsigned long long seed = 0;
  int horizon = 250;
};

void run_model_rollout(const ModelRolloutArgs& a);

}  // namespace f1ope::cli
