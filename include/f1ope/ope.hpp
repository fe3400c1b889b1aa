#pragma once
// Umbrella of the ope module: add every public header of the module here.
