// Centerline and raceline CSV readers (Track::from_csv, load_raceline_csv) on arbitrary bytes.
#include "f1ope/map/racelines.hpp"
#include "f1ope/map/track.hpp"
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace f1ope;
  const auto p = fuzz::write_scratch("track.csv", std::string(reinterpret_cast<const char*>(data), size));
  fuzz::expect_only_f1ope_errors([&] {
    const map::Track t = map::Track::from_csv(p);
    (void)t.project(0.0, 0.0);
  });
  fuzz::expect_only_f1ope_errors([&] { (void)map::load_raceline_csv(p, "raceline1"); });
  return 0;
}
