// Numbers in Status messages.
#pragma once

#include <cstdio>
#include <string>

namespace deform::detail {

/// x as a message shows it: 6 significant digits, an exponent where one is
/// needed (std::to_string prints 1e-50 as 0.000000).
inline std::string format_number(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", x);
  return buf;
}

}  // namespace deform::detail
