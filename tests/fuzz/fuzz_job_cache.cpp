// Benchmark job-cache entries (decode_job_entry: format, key, checksum, JSON types) and estimates
// files (parse_estimates).
#include "f1ope/eval/job_cache.hpp"
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace f1ope;
  const std::string text(reinterpret_cast<const char*>(data), size);
  fuzz::expect_only_f1ope_errors([&] {
    const eval::EstimatesFile f = eval::decode_job_entry("0123456789abcdef", text, "fuzz.json");
    (void)eval::encode_job_entry("0123456789abcdef", f);
  });
  fuzz::expect_only_f1ope_errors([&] { (void)eval::parse_estimates(text, "fuzz.json"); });
  return 0;
}
