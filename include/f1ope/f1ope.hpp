// Umbrella header: everything public in f1ope. Each module keeps its own umbrella
// (f1ope/<module>.hpp) up to date with the headers it adds.
#pragma once

#include "f1ope/core.hpp"
#include "f1ope/map.hpp"
#include "f1ope/sim.hpp"
#include "f1ope/agents.hpp"
#include "f1ope/data.hpp"
#include "f1ope/nn.hpp"
#include "f1ope/ope.hpp"
#include "f1ope/eval.hpp"
