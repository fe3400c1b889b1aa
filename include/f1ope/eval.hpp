#pragma once
// Umbrella of the eval module: add every public header of the module here.
#include "f1ope/eval/metrics.hpp"
#include "f1ope/eval/job_cache.hpp"
#include "f1ope/eval/artifacts.hpp"
#include "f1ope/eval/benchmark.hpp"
#include "f1ope/eval/methods.hpp"
#include "f1ope/eval/method_names.hpp"
#include "f1ope/eval/plots.hpp"
#include "f1ope/eval/report.hpp"
