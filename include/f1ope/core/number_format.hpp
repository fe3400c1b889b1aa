// Numbers as text without float artefacts: the shortest digits that read back to the same double,
// in Python repr's layout (agent names, messages, the lidar fan in cache keys).
#pragma once

#include <string>

namespace f1ope {

/// Shortest round-trip digits of v, Python repr layout: fixed notation for 1e-4 <= |v| < 1e16
/// ("5.0", not "5"; "1.18"), exponent notation otherwise ("1e-05"); "nan", "inf", "-0.0".
std::string format_number(double v);

}  // namespace f1ope
