#include "pdma/core/json_canonical.hpp"

#include <charconv>
#include <cmath>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <system_error>

namespace pdma::io {

std::string canonical_double(double x) {
  if (!std::isfinite(x)) throw std::invalid_argument("canonical_json: a number is not finite");
  if (x == 0.0) return std::signbit(x) ? "-0.0" : "0.0";
  // The shortest round-trip digits in scientific form, e.g. "-1.2247918e-01" (std::to_chars without a precision).
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof buf, x, std::chars_format::scientific);
  if (res.ec != std::errc()) throw std::invalid_argument("canonical_json: a number could not be formatted");
  const std::string text(buf, res.ptr);
  std::string out = text[0] == '-' ? "-" : "";
  const std::size_t e_pos = text.find('e');
  std::string digits;
  for (std::size_t i = out.size(); i < e_pos; ++i)
    if (text[i] != '.') digits += text[i];
  const int exponent = std::stoi(text.substr(e_pos + 1));  // x = d.ddd * 10^exponent
  const int n = static_cast<int>(digits.size());
  if (exponent >= -4 && exponent < 16) {  // positional, as Python's repr
    const int point = exponent + 1;        // digits before the decimal point
    if (point <= 0) {
      out.append("0.");
      out.append(static_cast<std::size_t>(-point), '0');
      out.append(digits);
    } else if (point >= n) {
      out.append(digits);
      out.append(static_cast<std::size_t>(point - n), '0');
      out.append(".0");
    } else {
      out.append(digits, 0, static_cast<std::size_t>(point));
      out.push_back('.');
      out.append(digits, static_cast<std::size_t>(point));
    }
    return out;
  }
  out.push_back(digits[0]);
  if (n > 1) {
    out.push_back('.');
    out.append(digits, 1);
  }
  const int a = std::abs(exponent);
  out.append(exponent < 0 ? "e-" : "e+");
  if (a < 10) out.push_back('0');
  out.append(std::to_string(a));
  return out;
}

namespace {

void write(const nlohmann::json& j, std::string& out) {
  switch (j.type()) {
    case nlohmann::json::value_t::object: {
      out += '{';
      bool first = true;
      for (const auto& [key, value] : j.items()) {  // std::map: sorted by the keys' bytes
        if (!first) out += ',';
        first = false;
        out += nlohmann::json(key).dump();
        out += ':';
        write(value, out);
      }
      out += '}';
      return;
    }
    case nlohmann::json::value_t::array: {
      out += '[';
      for (std::size_t i = 0; i < j.size(); ++i) {
        if (i > 0) out += ',';
        write(j[i], out);
      }
      out += ']';
      return;
    }
    case nlohmann::json::value_t::number_float:
      out += canonical_double(j.get<double>());
      return;
    case nlohmann::json::value_t::binary:
    case nlohmann::json::value_t::discarded:
      throw std::invalid_argument("canonical_json: a binary or discarded value has no JSON text");
    default:  // strings, integers, booleans, null: nlohmann writes them as Python does
      out += j.dump();
      return;
  }
}

}  // namespace

std::string canonical_json(const nlohmann::json& doc) {
  std::string out;
  write(doc, out);
  return out;
}

}  // namespace pdma::io
