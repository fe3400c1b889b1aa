#pragma once
// Umbrella of the data module: add every public header of the module here.
#include "f1ope/data/episode.hpp"
#include "f1ope/data/dataset.hpp"
#include "f1ope/data/hdf5_io.hpp"
#include "f1ope/data/rewards.hpp"
#include "f1ope/data/ground_truth.hpp"
#include "f1ope/data/protocol.hpp"
#include "f1ope/data/collection.hpp"
#include "f1ope/data/dataset_map.hpp"
#include "f1ope/data/render.hpp"
