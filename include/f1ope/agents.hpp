#pragma once
// Umbrella of the agents module: add every public header of the module here.
