#pragma once
// Umbrella of the map module: add every public header of the module here.
