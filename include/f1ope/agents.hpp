#pragma once
// Umbrella of the agents module: add every public header of the module here.
#include "f1ope/agents/agent_spec.hpp"
#include "f1ope/agents/delta_action.hpp"
#include "f1ope/agents/follow_the_gap.hpp"
#include "f1ope/agents/pure_pursuit.hpp"
#include "f1ope/agents/stochastic_agent.hpp"
#include "f1ope/agents/truncated_normal.hpp"
