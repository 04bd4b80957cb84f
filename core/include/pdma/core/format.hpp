// Numbers as text, for reports, messages and plot scripts: the one set of formatters every part uses.
#pragma once

#include <string>

namespace pdma {

/// `v` through one printf conversion for a double, e.g. format_printf("%.2f s", 1.234) = "1.23 s". `spec` must
/// hold exactly one double conversion (%f, %e, %g and their flags); the result is cut at 255 characters.
std::string format_printf(const char* spec, double v);

/// `v` with `significant` significant digits, shortest form (printf %.*g: "10.7657", "1e-06").
std::string format_general(double v, int significant = 6);

/// `v` with `decimals` digits after the point (printf %.*f: "0.358858").
std::string format_fixed(double v, int decimals);

}  // namespace pdma
