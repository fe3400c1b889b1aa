#pragma once
#include "f1ope/core/atomic_file.hpp"
#include "f1ope/core/error.hpp"
#include "f1ope/core/frames.hpp"
#include "f1ope/core/math.hpp"
#include "f1ope/core/progress.hpp"
#include "f1ope/core/rng.hpp"
#include "f1ope/core/version.hpp"
