#pragma once
// Umbrella of the sim module: add every public header of the module here.
#include "f1ope/sim/localization.hpp"
#include "f1ope/sim/termination.hpp"
#include "f1ope/sim/vehicle.hpp"
#include "f1ope/sim/world.hpp"
#include "f1ope/sim/world_config.hpp"
