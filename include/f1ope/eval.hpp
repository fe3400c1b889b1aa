#pragma once
// Umbrella of the eval module: add every public header of the module here.
#include "f1ope/eval/metrics.hpp"
