#pragma once
namespace f1ope {
/// Library version, e.g. "0.1.0" (from CMake's project version; compiled into the library, so the
/// header needs no definitions from the build). Commit and source hashes: core/provenance.hpp.
const char* version();
}  // namespace f1ope
