#pragma once
// Umbrella of the map module: add every public header of the module here.
#include "f1ope/map/occupancy_grid.hpp"
#include "f1ope/map/map_io.hpp"
#include "f1ope/map/distance_field.hpp"
#include "f1ope/map/raycast.hpp"
#include "f1ope/map/lidar.hpp"
#include "f1ope/map/track.hpp"
#include "f1ope/map/racelines.hpp"
#include "f1ope/map/track_map.hpp"
#include "f1ope/map/track_generator.hpp"
#include "f1ope/map/render.hpp"
