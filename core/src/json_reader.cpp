#include "pdma/core/json_reader.hpp"

#include <fstream>
#include <sstream>

namespace pdma::io {

std::string field_error(std::string_view source, std::string_view field, std::string_view message) {
  std::string out(source);
  out += ": field '";
  out += field.empty() ? std::string_view("(root)") : field;
  out += "': ";
  out += message;
  return out;
}

nlohmann::json parse_json_text(std::string_view text, std::string_view source) {
  try {
    return nlohmann::json::parse(text.begin(), text.end());
  } catch (const nlohmann::json::parse_error& e) {
    // e.byte is the 1-based offset of the failing character.
    std::size_t line = 1, col = 1;
    for (std::size_t i = 0; i + 1 < e.byte && i < text.size(); ++i) {
      if (text[i] == '\n') { ++line; col = 1; } else { ++col; }
    }
    throw InputError(std::string(source) + ": not valid JSON at line " + std::to_string(line) + ", column " +
                     std::to_string(col));
  } catch (const nlohmann::json::out_of_range& e) {
    // A number literal beyond the double range (e.g. 1e400): nlohmann throws out_of_range 406 without an offset,
    // so the literal quoted in its message is located in the text. Refused: pdma reads finite numbers only.
    const std::string what = e.what();
    const auto q1 = what.find('\''), q2 = what.rfind('\'');
    const std::string literal = (q1 != std::string::npos && q2 > q1) ? what.substr(q1 + 1, q2 - q1 - 1) : "";
    std::string where;
    if (const auto at = literal.empty() ? std::string_view::npos : text.find(literal); at != std::string_view::npos) {
      std::size_t line = 1, col = 1;
      for (std::size_t i = 0; i < at; ++i) {
        if (text[i] == '\n') { ++line; col = 1; } else { ++col; }
      }
      where = " at line " + std::to_string(line) + ", column " + std::to_string(col);
    }
    throw InputError(std::string(source) + ": number " + (literal.empty() ? std::string("literal") : "'" + literal + "'") +
                     where + " is out of the range of a double (expected a finite number)");
  }
}

nlohmann::json read_json_file(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    throw InputError(path.string() + ": no such file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path.string() + ": cannot be opened for reading");
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse_json_text(ss.str(), path.string());
}

std::string json_type_name(const nlohmann::json& j) {
  if (j.is_null()) return "null";
  if (j.is_boolean()) return "a boolean";
  if (j.is_number_integer()) return "an integer";
  if (j.is_number()) return "a number";
  if (j.is_string()) return "a string";
  if (j.is_array()) return "an array";
  if (j.is_object()) return "an object";
  return "an unsupported value";
}

ObjectReader::ObjectReader(const nlohmann::json& j, std::string source, std::string path)
    : j_(j), source_(std::move(source)), path_(std::move(path)) {
  if (!j_.is_object())
    throw InputError(field_error(source_, path_, "expected an object, got " + json_type_name(j_)));
}

std::string ObjectReader::field(std::string_view key) const {
  return path_.empty() ? std::string(key) : path_ + "." + std::string(key);
}

void ObjectReader::fail(std::string_view key, std::string_view message) const {
  throw InputError(field_error(source_, key.empty() ? path_ : field(key), message));
}

bool ObjectReader::has(std::string_view key) const { return j_.contains(key); }

const nlohmann::json& ObjectReader::at(std::string_view key) {
  auto it = j_.find(key);
  if (it == j_.end()) fail(key, "missing (required)");
  used_.emplace(key);
  return *it;
}

const nlohmann::json* ObjectReader::find(std::string_view key) {
  auto it = j_.find(key);
  if (it == j_.end()) return nullptr;
  used_.emplace(key);
  return &*it;
}

ObjectReader ObjectReader::object(std::string_view key) { return ObjectReader(at(key), source_, field(key)); }

void ObjectReader::finish() const {
  for (auto it = j_.begin(); it != j_.end(); ++it)
    if (used_.find(it.key()) == used_.end()) fail(it.key(), "unknown key");
}

}  // namespace pdma::io
