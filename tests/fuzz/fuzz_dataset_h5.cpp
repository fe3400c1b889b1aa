// HDF5 dataset reader (read_metadata, read_dataset) on arbitrary file bytes.
#include <H5Epublic.h>

#include "f1ope/data/hdf5_io.hpp"
#include "fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace f1ope;
  static const bool quiet = [] { return H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr) >= 0; }();
  (void)quiet;
  const auto p = fuzz::write_scratch("d.h5", std::string(reinterpret_cast<const char*>(data), size));
  fuzz::expect_only_f1ope_errors([&] { (void)data::read_metadata(p); });
  fuzz::expect_only_f1ope_errors([&] { (void)data::read_dataset(p); });
  return 0;
}
