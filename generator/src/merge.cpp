// Merging shards (run parts, MPI shards) into one canonical dataset file, with order-deterministic dedupe.
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <system_error>

#include "internal.hpp"
#include "pdma/core/error.hpp"
#include "pdma/generator/generate.hpp"

namespace pdma::generator {

void sync_directory(const std::filesystem::path& file) {
  const std::filesystem::path dir = file.has_parent_path() ? file.parent_path() : std::filesystem::path(".");
  const int fd = ::open(dir.c_str(), O_RDONLY);
  if (fd < 0) return;
  ::fsync(fd);
  ::close(fd);
}

std::vector<std::filesystem::path> list_parts(const std::filesystem::path& dir) {
  std::vector<std::filesystem::path> out;
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec)) return out;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    if (name.rfind("part-", 0) == 0 && name.size() > 8 && name.compare(name.size() - 3, 3, ".h5") == 0)
      out.push_back(e.path());
  }
  std::sort(out.begin(), out.end());
  return out;
}

MergeSummary merge_datasets(const std::vector<std::filesystem::path>& inputs, const std::filesystem::path& out,
                            bool force) {
  if (inputs.empty()) throw InputError("dataset merge: no input files");
  struct Input {
    std::filesystem::path path;
    dataset::Attributes attrs;
    std::int64_t first = 0, count = 0;
  };
  std::vector<Input> in;
  in.reserve(inputs.size());
  std::error_code ec;
  for (const auto& p : inputs) {
    if (std::filesystem::exists(out, ec) && std::filesystem::equivalent(p, out, ec))
      throw InputError(p.string() + ": the merge output cannot also be an input");
    dataset::Attributes a = dataset::read_attributes(p);
    dataset::require_provenance(a, p);
    if (!a.complete)
      throw InputError(p.string() + ": incomplete shard (complete = 0); finish it with `pdma generate --resume`");
    Input x{p, a, 0, 0};
    x.first = a.shard_first_topology.value_or(0);
    x.count = a.shard_n_topologies.value_or(a.n_topologies);
    in.push_back(std::move(x));
  }
  const dataset::Attributes& ref = in.front().attrs;
  for (const auto& x : in) {
    const dataset::Attributes& a = x.attrs;
    if (a.config != ref.config) {
      const std::string field = first_difference(ref.config, a.config);
      throw InputError(x.path.string() + ": made with a different config than " + in.front().path.string() +
                       " (field '" + field + "' differs)");
    }
  }
  std::stable_sort(in.begin(), in.end(), [](const Input& a, const Input& b) { return a.first < b.first; });
  std::int64_t next = 0;
  for (const auto& x : in) {
    if (x.first > next)
      throw InputError("dataset merge: topologies [" + std::to_string(next) + ", " + std::to_string(x.first) +
                       ") are in no input (next input: " + x.path.string() + ")");
    if (x.first < next)
      throw InputError(x.path.string() + ": topologies from " + std::to_string(x.first) +
                       " overlap another input (already covered up to " + std::to_string(next) + ")");
    next = x.first + x.count;
  }
  if (next != ref.n_topologies)
    throw InputError("dataset merge: topologies [" + std::to_string(next) + ", " + std::to_string(ref.n_topologies) +
                     ") are in no input");
  if (std::filesystem::exists(out, ec) && !force)
    throw InputError(out.string() + ": exists; use --force to overwrite it");

  dataset::Attributes attrs = ref;
  attrs.shard_first_topology.reset();
  attrs.shard_n_topologies.reset();
  attrs.complete = false;
  attrs.created_utc = dataset::utc_now_iso8601();
  const std::filesystem::path tmp = out.string() + ".tmp";
  MergeSummary sum;
  sum.inputs = static_cast<std::int64_t>(in.size());
  {
    dataset::DatasetWriter w(tmp, attrs);
    Deduper dedupe(attrs.n_agents);
    dataset::Rows block(attrs.n_agents), kept(attrs.n_agents);
    constexpr std::int64_t kBlock = 1 << 16;
    for (const auto& x : in) {
      const dataset::DatasetReader reader(x.path);
      const std::int64_t n = reader.n_samples();
      for (std::int64_t b = 0; b < n; b += kBlock) {
        reader.read(b, std::min(n, b + kBlock), block);
        if (attrs.dedupe) {
          kept.clear();
          for (std::size_t i = 0; i < block.size(); ++i)
            if (dedupe.insert(block, i)) kept.push_back_from(block, i);
          w.append(kept);
        } else {
          w.append(block);
        }
      }
    }
    sum.duplicates_dropped = dedupe.dropped();
    w.set_complete();
    w.close();
  }
  if (std::rename(tmp.c_str(), out.c_str()) != 0)
    throw std::runtime_error(tmp.string() + ": cannot rename to " + out.string() + ": " + std::strerror(errno));
  sync_directory(out);
  dataset::DatasetReader check(out);
  sum.samples = check.n_samples();
  sum.content_hash = check.content_hash();
  return sum;
}

}  // namespace pdma::generator
