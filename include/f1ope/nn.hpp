#pragma once
// Umbrella of the nn module: add every public header of the module here.
#include "f1ope/nn/adam.hpp"
#include "f1ope/nn/cpu_dispatch.hpp"
#include "f1ope/nn/denormals.hpp"
#include "f1ope/nn/loss.hpp"
#include "f1ope/nn/mlp.hpp"
#include "f1ope/nn/parallel.hpp"
#include "f1ope/nn/serialize.hpp"
