// Flush-to-zero / denormals-are-zero for float training. Denormal floats build up in Adam's
// second moments and in small gradients after ~1500 steps and make x86 arithmetic ~10x slower;
// FTZ/DAZ is a per-thread MXCSR setting, so it must be set on EVERY training thread (inside each
// OpenMP parallel region, not once in main).
#pragma once

#if defined(__SSE3__) || defined(__x86_64__)
#include <pmmintrin.h>
#include <xmmintrin.h>
#define F1OPE_HAVE_MXCSR 1
#endif

namespace f1ope::nn {

/// RAII: enables FTZ and DAZ on the calling thread, restores the previous modes on destruction.
class ScopedFlushDenormals {
 public:
  ScopedFlushDenormals() {
#ifdef F1OPE_HAVE_MXCSR
    ftz_ = _MM_GET_FLUSH_ZERO_MODE();
    daz_ = _MM_GET_DENORMALS_ZERO_MODE();
    _MM_SET_FLUSH_ZERO_MODE(_MM_FLUSH_ZERO_ON);
    _MM_SET_DENORMALS_ZERO_MODE(_MM_DENORMALS_ZERO_ON);
#endif
  }
  ~ScopedFlushDenormals() {
#ifdef F1OPE_HAVE_MXCSR
    _MM_SET_FLUSH_ZERO_MODE(ftz_);
    _MM_SET_DENORMALS_ZERO_MODE(daz_);
#endif
  }
  ScopedFlushDenormals(const ScopedFlushDenormals&) = delete;
  ScopedFlushDenormals& operator=(const ScopedFlushDenormals&) = delete;

  /// True when both FTZ and DAZ are on for the calling thread.
  static bool active() {
#ifdef F1OPE_HAVE_MXCSR
    return _MM_GET_FLUSH_ZERO_MODE() == _MM_FLUSH_ZERO_ON && _MM_GET_DENORMALS_ZERO_MODE() == _MM_DENORMALS_ZERO_ON;
#else
    return false;
#endif
  }

 private:
  unsigned int ftz_ = 0;
  unsigned int daz_ = 0;
};

}  // namespace f1ope::nn
