#pragma once
namespace f1ope {
/// Library version, e.g. "0.1.0" (from CMake's project version).
inline const char* version() { return F1OPE_VERSION_STRING; }
}  // namespace f1ope
