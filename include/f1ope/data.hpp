#pragma once
// Umbrella of the data module: add every public header of the module here.
