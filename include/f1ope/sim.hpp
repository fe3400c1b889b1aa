#pragma once
// Umbrella of the sim module: add every public header of the module here.
