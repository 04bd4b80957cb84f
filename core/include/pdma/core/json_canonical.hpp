// The canonical text of a JSON document that pdma hashes (model files, docs/formats.md "Hash"): the text that
// Python writes with json.dumps(doc, sort_keys=True, separators=(",", ":"), ensure_ascii=False) for the document
// as json.load reads it, so that a model file can be hashed in Python as well as here.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

namespace pdma::io {

/// Object keys sorted by their UTF-8 bytes, no whitespace, strings in UTF-8 with JSON's escapes (\u00XX, lower-case,
/// for the other control characters), integers as integers, other numbers as Python's repr() writes a float: the
/// shortest digits that read back to the same double, positional when the decimal exponent e is in -4 <= e < 16
/// (with ".0" when integral), else d.ddde+XX / d.ddde-XX. Throws std::invalid_argument for a non-finite number or a
/// binary value (neither exists in a parsed JSON text).
std::string canonical_json(const nlohmann::json& doc);

/// One double as canonical_json() writes it (Python's repr(float)).
std::string canonical_double(double x);

}  // namespace pdma::io
