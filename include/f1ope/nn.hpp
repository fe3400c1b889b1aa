#pragma once
// Umbrella of the nn module: add every public header of the module here.
