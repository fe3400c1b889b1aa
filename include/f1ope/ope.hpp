#pragma once
// Umbrella of the ope module: add every public header of the module here.
#include "f1ope/ope/trajectory_batch.hpp"
#include "f1ope/ope/start_groups.hpp"
#include "f1ope/ope/is/estimators.hpp"
#include "f1ope/ope/is/evaluation.hpp"
#include "f1ope/ope/mb/dynamics_model.hpp"
#include "f1ope/ope/mb/delta_head.hpp"
#include "f1ope/ope/fqe/c51.hpp"
#include "f1ope/ope/fqe/fqe.hpp"
#include "f1ope/ope/dr/dr.hpp"
#include "f1ope/ope/mb/transitions.hpp"
#include "f1ope/ope/mb/rollout.hpp"
#include "f1ope/ope/mb/simulation_baseline.hpp"
