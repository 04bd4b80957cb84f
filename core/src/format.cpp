// Numbers as text (format.hpp).
#include "pdma/core/format.hpp"

#include <cstdio>

namespace pdma {

std::string format_printf(const char* spec, double v) {
  char buf[256];
  const int n = std::snprintf(buf, sizeof buf, spec, v);
  return n < 0 ? std::string() : std::string(buf);
}

std::string format_general(double v, int significant) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", significant, v);
  return buf;
}

std::string format_fixed(double v, int decimals) {
  char buf[384];  // %.*f of 1e308 with a few decimals
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

}  // namespace pdma
