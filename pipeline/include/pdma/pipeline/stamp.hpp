// Step stamps and crash-safe files. A step is up to date when its stamp (OUT/stamps/STEP.json) records the same key
// — SHA-256 of the step's canonical config and of its inputs' content hashes — and every output it lists still has
// the recorded content (size and mtime as a shortcut; SHA-256 when they differ). Outputs are written to a temporary
// name, fsynced and renamed; the stamp is written last, the same way, so a kill at any moment leaves either the old
// complete state or outputs without a stamp (the step then reruns).
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

namespace pdma::pipeline {

/// One output file as recorded in a stamp.
struct FileRecord {
  std::string path;           ///< relative to the output folder, '/'-separated
  std::string sha256;         ///< of the file's bytes
  std::uintmax_t size = 0;    ///< bytes
  std::int64_t mtime_ns = 0;  ///< last write time when recorded (ns since the file clock's epoch)
};

/// What a step leaves behind when it completes.
struct Stamp {
  std::string step;
  std::string key;                 ///< step_key(config, inputs)
  nlohmann::json config;           ///< the step's canonical settings
  nlohmann::json inputs;           ///< input name -> SHA-256
  std::vector<FileRecord> outputs;
  std::string started_utc, finished_utc;
  double seconds = 0.0;            ///< wall time of the step's run
  nlohmann::json info;             ///< step-specific results (counts, metrics, timings) used by the report

  nlohmann::json to_json() const;
  /// Throws std::runtime_error on a malformed stamp.
  static Stamp from_json(const nlohmann::json& j);
};

/// SHA-256 (hex) of a file's bytes. Throws pdma::InputError when it cannot be read.
std::string file_sha256(const std::filesystem::path& path);
/// The key of a step: SHA-256 of {"step", "config", "inputs", "pdma"} as compact JSON (sorted keys).
std::string step_key(std::string_view step, const nlohmann::json& config, const nlohmann::json& inputs);
/// Records `out_dir / rel` (hash, size, mtime).
FileRecord record_file(const std::filesystem::path& out_dir, const std::string& rel);
/// Why the recorded output no longer stands ("missing", "modified"), or "" when it still has its recorded
/// content. Size and mtime equal: trusted; otherwise the bytes are hashed again.
std::string output_change(const std::filesystem::path& out_dir, const FileRecord& rec);

/// Reads a stamp; nothing when it is absent or unreadable (a damaged stamp only makes its step rerun).
std::optional<Stamp> read_stamp(const std::filesystem::path& path);
/// Writes a stamp atomically.
void write_stamp(const std::filesystem::path& path, const Stamp& stamp);

/// Writes `text` to `path` through "<path>.tmp": write, fsync, rename, fsync of the folder. Creates the folder.
void write_file_atomic(const std::filesystem::path& path, std::string_view text);
/// Renames `from` onto `to` (same file system) after fsyncing `from`, then fsyncs `to`'s folder.
void commit_file(const std::filesystem::path& from, const std::filesystem::path& to);

}  // namespace pdma::pipeline
