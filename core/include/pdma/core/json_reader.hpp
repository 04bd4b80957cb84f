// Strict, typed reading of JSON documents at pdma's edges (graph files, configs, cases, scenarios, models).
// Every error names the source file, the field path (e.g. "topology.k", "edges[3][1]") and what was expected,
// and is thrown as pdma::InputError. Unknown keys are refused by finish().
#pragma once

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <set>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include <nlohmann/json.hpp>

#include "pdma/core/error.hpp"

namespace pdma::io {

/// Parses a whole file as JSON; a missing file or a syntax error is an InputError naming the file.
nlohmann::json read_json_file(const std::filesystem::path& path);

/// Parses text as JSON; `source` names it in error messages.
nlohmann::json parse_json_text(std::string_view text, std::string_view source);

/// Human name of a JSON value's type, for "expected X, got Y" messages.
std::string json_type_name(const nlohmann::json& j);

/// A view of one JSON object that hands out typed fields and remembers which keys were read.
class ObjectReader {
 public:
  /// `source`: the file (or "<string>"); `path`: the object's field path ("" for the root).
  ObjectReader(const nlohmann::json& j, std::string source, std::string path = "");

  bool has(std::string_view key) const;
  /// The raw value of a required key (marks it as read).
  const nlohmann::json& at(std::string_view key);
  /// The raw value, or nullptr when absent (marks it as read when present).
  const nlohmann::json* find(std::string_view key);

  template <class T> T get(std::string_view key) { return convert<T>(at(key), field(key)); }
  template <class T> T get_or(std::string_view key, T fallback) {
    const nlohmann::json* v = find(key);
    return v ? convert<T>(*v, field(key)) : fallback;
  }
  /// A nested object, as a reader of its own (call finish() on it too).
  ObjectReader object(std::string_view key);

  /// Throws for the first key that was never read: "unknown key".
  void finish() const;

  /// "topology.k" for key "k" of object "topology".
  std::string field(std::string_view key) const;
  const std::string& source() const noexcept { return source_; }
  const std::string& path() const noexcept { return path_; }
  [[noreturn]] void fail(std::string_view key, std::string_view message) const;

  /// Converts one value; `field` names it in the error. Supports bool, integers (range-checked),
  /// double (finite), std::string, and std::vector of those.
  template <class T> T convert(const nlohmann::json& v, const std::string& field) const;

 private:
  const nlohmann::json& j_;
  std::string source_;
  std::string path_;
  std::set<std::string, std::less<>> used_;
};

/// Error text in pdma's one format: "<source>: field '<field>': <message>".
std::string field_error(std::string_view source, std::string_view field, std::string_view message);

namespace detail {
template <class T> struct is_vector : std::false_type {};
template <class T, class A> struct is_vector<std::vector<T, A>> : std::true_type {};
}  // namespace detail

template <class T>
T ObjectReader::convert(const nlohmann::json& v, const std::string& fld) const {
  auto bad = [&](std::string_view expected) {
    throw InputError(field_error(source_, fld, std::string("expected ") + std::string(expected) + ", got " +
                                                   json_type_name(v)));
  };
  if constexpr (std::is_same_v<T, bool>) {
    if (!v.is_boolean()) bad("a boolean");
    return v.get<bool>();
  } else if constexpr (std::is_integral_v<T>) {
    if (!v.is_number_integer()) {
      if (v.is_number_float()) {
        const double d = v.get<double>();
        if (std::isfinite(d) && d == std::floor(d) && std::abs(d) < 9.0e15) {
          const auto i = static_cast<std::int64_t>(d);
          if (i >= static_cast<std::int64_t>(std::numeric_limits<T>::min()) &&
              static_cast<long double>(i) <= static_cast<long double>(std::numeric_limits<T>::max()))
            return static_cast<T>(i);
        }
      }
      bad("an integer");
    }
    if (v.is_number_unsigned()) {
      const auto u = v.get<std::uint64_t>();
      if (u > static_cast<std::uint64_t>(std::numeric_limits<T>::max()))
        throw InputError(field_error(source_, fld, "integer " + std::to_string(u) + " is out of range"));
      return static_cast<T>(u);
    }
    const auto i = v.get<std::int64_t>();
    if (i < static_cast<std::int64_t>(std::numeric_limits<T>::min()) ||
        (i > 0 && static_cast<std::uint64_t>(i) > static_cast<std::uint64_t>(std::numeric_limits<T>::max())))
      throw InputError(field_error(source_, fld, "integer " + std::to_string(i) + " is out of range"));
    return static_cast<T>(i);
  } else if constexpr (std::is_floating_point_v<T>) {
    if (!v.is_number()) bad("a number");
    const double d = v.get<double>();
    if (!std::isfinite(d)) throw InputError(field_error(source_, fld, "expected a finite number"));
    return static_cast<T>(d);
  } else if constexpr (std::is_same_v<T, std::string>) {
    if (!v.is_string()) bad("a string");
    return v.get<std::string>();
  } else if constexpr (detail::is_vector<T>::value) {
    if (!v.is_array()) bad("an array");
    T out;
    out.reserve(v.size());
    for (std::size_t i = 0; i < v.size(); ++i)
      out.push_back(convert<typename T::value_type>(v[i], fld + "[" + std::to_string(i) + "]"));
    return out;
  } else {
    static_assert(sizeof(T) == 0, "unsupported type for ObjectReader::convert");
  }
}

}  // namespace pdma::io
