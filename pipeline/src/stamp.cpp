// Stamps, content hashes and atomic file replacement (see stamp.hpp).
#include "pdma/pipeline/stamp.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <vector>

#include "pdma/core/error.hpp"
#include "pdma/core/sha256.hpp"
#include "pdma/core/version.hpp"

namespace pdma::pipeline {

namespace fs = std::filesystem;

namespace {

void fsync_path(const fs::path& p, bool directory) {
  const int fd = ::open(p.c_str(), directory ? (O_RDONLY | O_DIRECTORY) : O_RDONLY);
  if (fd < 0) return;  // best effort (e.g. a file system without directory fsync)
  (void)::fsync(fd);
  ::close(fd);
}

std::int64_t mtime_ns_of(const fs::path& p) {
  const auto t = fs::last_write_time(p);
  return std::chrono::duration_cast<std::chrono::nanoseconds>(t.time_since_epoch()).count();
}

}  // namespace

std::string file_sha256(const fs::path& path) {
  const int fd = ::open(path.c_str(), O_RDONLY);
  if (fd < 0) throw InputError(path.string() + ": cannot be read (" + std::strerror(errno) + ")");
  Sha256 h;
  std::vector<char> buf(1 << 20);
  for (;;) {
    const ssize_t n = ::read(fd, buf.data(), buf.size());
    if (n < 0) {
      if (errno == EINTR) continue;
      const int err = errno;
      ::close(fd);
      throw InputError(path.string() + ": read failed (" + std::strerror(err) + ")");
    }
    if (n == 0) break;
    h.update(buf.data(), static_cast<std::size_t>(n));
  }
  ::close(fd);
  return h.hex();
}

std::string step_key(std::string_view step, const nlohmann::json& config, const nlohmann::json& inputs) {
  // nlohmann::json objects keep their keys sorted, so dump() is canonical for equal documents.
  const nlohmann::json doc = {{"step", std::string(step)}, {"config", config}, {"inputs", inputs}, {"pdma", kVersion}};
  return sha256_hex(doc.dump());
}

FileRecord record_file(const fs::path& out_dir, const std::string& rel) {
  const fs::path p = out_dir / rel;
  FileRecord r;
  r.path = rel;
  r.sha256 = file_sha256(p);
  r.size = fs::file_size(p);
  r.mtime_ns = mtime_ns_of(p);
  return r;
}

std::string output_change(const fs::path& out_dir, const FileRecord& rec) {
  const fs::path p = out_dir / rec.path;
  std::error_code ec;
  if (!fs::is_regular_file(p, ec)) return "output " + rec.path + " missing";
  const auto size = fs::file_size(p, ec);
  if (ec) return "output " + rec.path + " unreadable";
  if (size != rec.size) return "output " + rec.path + " modified";
  if (mtime_ns_of(p) == rec.mtime_ns) return "";
  try {
    if (file_sha256(p) == rec.sha256) return "";
  } catch (const InputError&) {
    return "output " + rec.path + " unreadable";
  }
  return "output " + rec.path + " modified";
}

nlohmann::json Stamp::to_json() const {
  nlohmann::json outs = nlohmann::json::array();
  for (const auto& o : outputs)
    outs.push_back({{"path", o.path}, {"sha256", o.sha256}, {"size", o.size}, {"mtime_ns", o.mtime_ns}});
  return {{"format", "pdma-pipeline-stamp"},
          {"version", 1},
          {"step", step},
          {"key", key},
          {"config", config},
          {"inputs", inputs},
          {"outputs", outs},
          {"started_utc", started_utc},
          {"finished_utc", finished_utc},
          {"seconds", seconds},
          {"info", info}};
}

Stamp Stamp::from_json(const nlohmann::json& j) {
  if (!j.is_object() || j.value("format", "") != "pdma-pipeline-stamp" || j.value("version", 0) != 1)
    throw std::runtime_error("not a pipeline stamp");
  Stamp s;
  s.step = j.at("step").get<std::string>();
  s.key = j.at("key").get<std::string>();
  s.config = j.at("config");
  s.inputs = j.at("inputs");
  for (const auto& o : j.at("outputs")) {
    FileRecord r;
    r.path = o.at("path").get<std::string>();
    r.sha256 = o.at("sha256").get<std::string>();
    r.size = o.at("size").get<std::uintmax_t>();
    r.mtime_ns = o.at("mtime_ns").get<std::int64_t>();
    s.outputs.push_back(std::move(r));
  }
  s.started_utc = j.at("started_utc").get<std::string>();
  s.finished_utc = j.at("finished_utc").get<std::string>();
  s.seconds = j.at("seconds").get<double>();
  s.info = j.at("info");
  return s;
}

std::optional<Stamp> read_stamp(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::nullopt;
  try {
    return Stamp::from_json(nlohmann::json::parse(in));
  } catch (const std::exception&) {
    return std::nullopt;
  }
}

void write_stamp(const fs::path& path, const Stamp& stamp) { write_file_atomic(path, stamp.to_json().dump(1) + "\n"); }

void write_file_atomic(const fs::path& path, std::string_view text) {
  if (path.has_parent_path()) fs::create_directories(path.parent_path());
  fs::path tmp = path;
  tmp += ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw InputError(tmp.string() + ": cannot be opened for writing");
    out.write(text.data(), static_cast<std::streamsize>(text.size()));
    out.close();
    if (!out) throw InputError(tmp.string() + ": write failed");
  }
  commit_file(tmp, path);
}

void commit_file(const fs::path& from, const fs::path& to) {
  fsync_path(from, false);
  if (to.has_parent_path()) fs::create_directories(to.parent_path());
  fs::rename(from, to);
  fsync_path(to.has_parent_path() ? to.parent_path() : fs::path("."), true);
}

}  // namespace pdma::pipeline
