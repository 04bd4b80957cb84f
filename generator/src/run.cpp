// A generator run: pre-checks, chunk loop (parts written atomically), the virtual index, resume, MPI sharding,
// signals, progress and the final merge.
//
// Crash safety. While a run is in progress, "<out>.parts/part-NNNNNNNN.h5" holds chunk NNNNNNNN (topologies
// [N*chunk_size, (N+1)*chunk_size)): each part is written as "<part>.tmp", closed, fsynced and renamed, so a part
// file either exists complete or not at all. After each chunk, <out> is rewritten (again through a temporary file
// and a rename) as an HDF5 file with complete = 0 whose datasets are virtual datasets concatenating the contiguous
// prefix of finished parts. Hence <out> is, at every instant, a readable format-v1 file with all completed chunks,
// whatever kills the process. When the last chunk is done the parts are merged into the canonical <out>
// (complete = 1; contiguous storage, dedupe applied) and the parts directory is removed.
#include <omp.h>


#include <array>
#include <atomic>
#include <chrono>
#include <future>
#include <cinttypes>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <stdexcept>
#include <system_error>

#ifdef PDMA_GENERATOR_MPI
#include <mpi.h>
#endif

#include "internal.hpp"
#include "pdma/core/error.hpp"
#include "pdma/generator/generate.hpp"

namespace pdma::generator {
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

/// The process group: one process, or the MPI world.
class Comm {
 public:
  Comm() {
#ifdef PDMA_GENERATOR_MPI
    if (mpi_available()) {
      int init = 0;
      MPI_Initialized(&init);
      if (!init) {
        int provided = 0;
        MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided);
        owns_ = true;
      }
      MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
      MPI_Comm_size(MPI_COMM_WORLD, &size_);
    }
#endif
  }
  ~Comm() {
#ifdef PDMA_GENERATOR_MPI
    if (owns_) {
      int fin = 0;
      MPI_Finalized(&fin);
      if (!fin) MPI_Finalize();
    }
#endif
  }
  Comm(const Comm&) = delete;
  Comm& operator=(const Comm&) = delete;

  int rank() const noexcept { return rank_; }
  int size() const noexcept { return size_; }

  /// true on every rank when `v` is true on every rank.
  bool all(bool v) const {
#ifdef PDMA_GENERATOR_MPI
    if (size_ > 1) {
      int in = v ? 1 : 0, out = 0;
      MPI_Allreduce(&in, &out, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD);
      return out != 0;
    }
#endif
    return v;
  }
  bool any(bool v) const { return !all(!v); }
  /// Element-wise sum over ranks.
  void sum(std::int64_t* v, int n) const {
#ifdef PDMA_GENERATOR_MPI
    if (size_ > 1) MPI_Allreduce(MPI_IN_PLACE, v, n, MPI_INT64_T, MPI_SUM, MPI_COMM_WORLD);
#endif
    (void)v;
    (void)n;
  }
  void barrier() const {
#ifdef PDMA_GENERATOR_MPI
    if (size_ > 1) MPI_Barrier(MPI_COMM_WORLD);
#endif
  }
  /// A failure on one rank of several cannot be reported collectively: print and abort the job.
  [[noreturn]] void abort_job(const std::string& what) const {
    std::cerr << "pdma: rank " << rank_ << " failed: " << what << std::endl;
#ifdef PDMA_GENERATOR_MPI
    MPI_Abort(MPI_COMM_WORLD, 1);
#endif
    std::abort();
  }

 private:
  int rank_ = 0;
  int size_ = 1;
  bool owns_ = false;
};

/// Runs `f` on every rank; if it throws an InputError on any rank, every rank throws one (no rank left waiting).
template <class F>
void collectively(const Comm& comm, F&& f) {
  std::string message;
  bool ok = true;
  try {
    f();
  } catch (const InputError& e) {
    ok = false;
    message = e.what();
  }
  if (!comm.all(ok)) throw InputError(ok ? std::string("another MPI rank refused the run (see its message)") : message);
}

enum class Start { fresh, resume, already_complete };

std::filesystem::path parts_dir_of(const std::filesystem::path& out) { return out.string() + ".parts"; }

std::string part_name(std::int64_t chunk) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "part-%08" PRId64 ".h5", chunk);
  return buf;
}

/// Decides how to start from what exists at `out`; throws InputError for every refusal.
Start precheck(const GeneratorConfig& config, const RunOptions& opt) {
  const std::filesystem::path& out = opt.out;
  const std::filesystem::path parts = parts_dir_of(out);
  std::error_code ec;
  if (out.empty()) throw InputError("generate: no output file given (--out)");
  const std::filesystem::path parent = out.has_parent_path() ? out.parent_path() : std::filesystem::path(".");
  if (!std::filesystem::is_directory(parent, ec))
    throw InputError(out.string() + ": the directory " + parent.string() + " does not exist");
  if (opt.force) return Start::fresh;
  if (std::filesystem::exists(out, ec)) {
    const dataset::Attributes a = dataset::read_attributes(out);  // InputError for foreign / corrupted files
    dataset::require_provenance(a, out);
    const std::string canonical = config.canonical_json();
    const std::string diff = first_difference(a.config, canonical);
    if (a.complete) {
      if (!opt.resume)
        throw InputError(out.string() + ": a complete dataset already exists; use --force to overwrite it");
      if (!diff.empty())
        throw InputError(out.string() + ": --resume refused: the file was made with a different config (field '" +
                         diff + "' differs)");
      return Start::already_complete;
    }
    if (!opt.resume)
      throw InputError(out.string() + ": an incomplete dataset (interrupted run) exists; use --resume to continue it "
                                      "or --force to start over");
    if (!diff.empty())
      throw InputError(out.string() + ": --resume refused: the file was made with a different config (field '" + diff +
                       "' differs)");
    return Start::resume;
  }
  if (std::filesystem::exists(parts, ec)) {
    if (!opt.resume)
      throw InputError(parts.string() + ": parts of an interrupted run exist; use --resume to continue it or --force "
                                        "to start over");
    return Start::resume;
  }
  return Start::fresh;
}

/// Checks an existing part against the config and its chunk; returns its row count.
std::int64_t validate_part(const std::filesystem::path& path, const GeneratorConfig& config, std::int64_t chunk) {
  const dataset::DatasetReader r(path);
  const dataset::Attributes& a = r.attributes();
  dataset::require_provenance(a, path);
  const std::string diff = first_difference(a.config, config.canonical_json());
  if (!diff.empty())
    throw InputError(path.string() + ": --resume refused: this part was made with a different config (field '" + diff +
                     "' differs)");
  const std::int64_t first = chunk * config.chunk_size;
  const std::int64_t count = std::min<std::int64_t>(config.chunk_size, config.n_topologies - first);
  if (!a.complete || a.shard_first_topology.value_or(-1) != first || a.shard_n_topologies.value_or(-1) != count)
    throw InputError(path.string() + ": not the complete part of chunk " + std::to_string(chunk) + " (topologies [" +
                     std::to_string(first) + ", " + std::to_string(first + count) + "))");
  return r.n_samples();
}

}  // namespace

bool mpi_available() noexcept {
#ifdef PDMA_GENERATOR_MPI
  return std::getenv("OMPI_COMM_WORLD_SIZE") != nullptr || std::getenv("PMIX_RANK") != nullptr ||
         std::getenv("PMI_SIZE") != nullptr;
#else
  return false;
#endif
}

RunSummary run_generation(const GeneratorConfig& config, const RunOptions& opt) {
  const auto t_start = Clock::now();
  config.validate();
  Comm comm;
  RunSummary sum;
  sum.ranks = comm.size();
  sum.rank = comm.rank();
  sum.threads = opt.threads > 0 ? opt.threads : omp_get_max_threads();
  const std::filesystem::path& out = opt.out;
  const std::filesystem::path parts = parts_dir_of(out);
  const std::int64_t n_chunks = config.n_chunks();

  Start start = Start::fresh;
  collectively(comm, [&] { start = precheck(config, opt); });
  if (start == Start::already_complete) {
    // A run killed after the merge had replaced the file but before it removed the parts: they are not needed.
    if (comm.rank() == 0) {
      std::error_code ec;
      std::filesystem::remove_all(parts, ec);
    }
    const dataset::DatasetReader r(out);
    sum.samples = r.n_samples();
    sum.topologies_done = config.n_topologies;
    sum.complete = true;
    sum.already_complete = true;
    sum.content_hash = r.content_hash();
    sum.seconds = seconds_since(t_start);
    return sum;
  }

  dataset::Attributes index_attrs = config.attributes();
  std::error_code ec;
  if (comm.rank() == 0) {
    collectively(comm, [&] {
      if (start == Start::fresh) {
        std::filesystem::remove(out, ec);
        std::filesystem::remove_all(parts, ec);
      }
      std::filesystem::create_directories(parts, ec);
      if (ec) throw InputError(parts.string() + ": cannot create the parts directory: " + ec.message());
      if (start == Start::fresh) {
        index_attrs.shard_first_topology = 0;
        index_attrs.shard_n_topologies = 0;
        dataset::write_virtual_index(out, index_attrs, {});
      }
    });
  } else {
    collectively(comm, [] {});
  }

  // Existing parts (resume): each rank validates its own chunks; stale temporaries are removed.
  std::vector<std::int64_t> part_rows(static_cast<std::size_t>(n_chunks), -1);
  std::int64_t my_topologies = 0, my_samples = 0;
  collectively(comm, [&] {
    for (std::int64_t c = comm.rank(); c < n_chunks; c += comm.size()) {
      const std::filesystem::path p = parts / part_name(c);
      std::filesystem::remove(p.string() + ".tmp", ec);
      if (start == Start::resume && std::filesystem::exists(p, ec)) {
        part_rows[static_cast<std::size_t>(c)] = validate_part(p, config, c);
        my_topologies += std::min<std::int64_t>(config.chunk_size, config.n_topologies - c * config.chunk_size);
        my_samples += part_rows[static_cast<std::size_t>(c)];
      }
    }
  });

  // Rank 0 keeps <out> as the virtual index of the finished prefix of chunks.
  std::int64_t index_prefix = -1;  // chunks [0, index_prefix) are in the current index
  auto update_index = [&] {
    std::int64_t c = 0;
    std::vector<dataset::IndexPart> list;
    for (; c < n_chunks; ++c) {
      auto& rows = part_rows[static_cast<std::size_t>(c)];
      const std::filesystem::path p = parts / part_name(c);
      if (rows < 0) {
        if (!std::filesystem::exists(p, ec)) break;
        rows = dataset::DatasetReader(p).n_samples();  // another rank's finished part (renamed atomically)
      }
      list.push_back({out.filename().string() + ".parts/" + part_name(c), rows});
    }
    if (c == index_prefix) return;
    index_prefix = c;
    index_attrs.shard_first_topology = 0;
    index_attrs.shard_n_topologies = std::min<std::int64_t>(c * config.chunk_size, config.n_topologies);
    dataset::write_virtual_index(out, index_attrs, list);
  };

  ChunkGenerator gen(config);
  // Two buffers: chunk k is written (HDF5, fsync, rename, index) by a writer thread while chunk k+1 is computed.
  std::array<dataset::Rows, 2> buffers = {dataset::Rows(config.n_agents), dataset::Rows(config.n_agents)};
  int current = 0;
  std::future<void> pending;
  auto wait_pending = [&] {
    if (pending.valid()) pending.get();  // rethrows the writer's exception
  };
  auto write_part = [&](std::int64_t c, std::int64_t first, std::int64_t count, const dataset::Rows& rows) {
    dataset::Attributes pa = config.attributes();
    pa.shard_first_topology = first;
    pa.shard_n_topologies = count;
    const std::filesystem::path p = parts / part_name(c);
    const std::filesystem::path tmp = p.string() + ".tmp";
    {
      dataset::DatasetWriter w(tmp, pa);
      w.append(rows);
      w.set_complete();
      w.close();
    }
    std::filesystem::rename(tmp, p);
    sync_directory(p);
    part_rows[static_cast<std::size_t>(c)] = static_cast<std::int64_t>(rows.size());
    if (comm.rank() == 0) update_index();
  };
  std::int64_t totals[2] = {my_topologies, my_samples};  // all ranks: topologies and samples done
  comm.sum(totals, 2);
  const std::int64_t topologies_at_start = totals[0];
  const std::int64_t samples_at_start = totals[1];
  const auto t_loop = Clock::now();
  auto last_report = Clock::now() - std::chrono::hours(1);

  // Progress (rank 0): `topologies_done` / `samples_done` over all ranks.
  auto report = [&](std::int64_t topologies_done, std::int64_t samples_done, bool force_report) {
    if (!opt.on_progress || comm.rank() != 0) return;
    if (!force_report && seconds_since(last_report) < opt.progress_interval_s) return;
    last_report = Clock::now();
    Progress p;
    p.topologies_done = topologies_done;
    p.n_topologies = config.n_topologies;
    p.samples_done = samples_done;
    p.samples_this_run = samples_done - samples_at_start;
    p.elapsed_s = seconds_since(t_loop);
    p.samples_per_s = p.elapsed_s > 0 ? static_cast<double>(p.samples_this_run) / p.elapsed_s : 0.0;
    const std::int64_t new_topologies = topologies_done - topologies_at_start;
    if (new_topologies > 0 && p.elapsed_s > 0)
      p.eta_s = p.elapsed_s * static_cast<double>(config.n_topologies - topologies_done) /
                static_cast<double>(new_topologies);
    opt.on_progress(p);
  };
  if (comm.rank() == 0) {
    try {
      update_index();
    } catch (const std::exception& e) {
      if (comm.size() > 1) comm.abort_job(e.what());
      throw;
    }
  }
  report(totals[0], totals[1], true);

  bool stopped = false;
  std::int64_t samples_this_run = 0;
  const std::int64_t rounds = (n_chunks + comm.size() - 1) / comm.size();
  for (std::int64_t round = 0; round < rounds; ++round) {
    const std::int64_t c = round * comm.size() + comm.rank();
    std::int64_t round_delta[2] = {0, 0};
    try {
      if (c < n_chunks && part_rows[static_cast<std::size_t>(c)] < 0) {
        const std::int64_t first = c * config.chunk_size;
        const std::int64_t count = std::min<std::int64_t>(config.chunk_size, config.n_topologies - first);
        const std::int64_t base_t = totals[0], base_s = totals[1];
        const double spt = base_t > 0 ? static_cast<double>(base_s) / static_cast<double>(base_t) : 0.0;
        dataset::Rows& rows = buffers[static_cast<std::size_t>(current)];
        gen.generate(first, count, rows, sum.threads, [&](std::int64_t done) {
          // Within a chunk only this rank's count is known; other ranks are assumed to keep pace.
          const std::int64_t est = done * comm.size();
          report(base_t + est, base_s + static_cast<std::int64_t>(spt * static_cast<double>(est)), false);
        });
        wait_pending();
        pending = std::async(std::launch::async, write_part, c, first, count, std::cref(rows));
        current ^= 1;
        round_delta[0] = count;
        round_delta[1] = static_cast<std::int64_t>(rows.size());
        samples_this_run += round_delta[1];
      } else if (comm.rank() == 0) {
        wait_pending();
        update_index();  // other ranks' parts
      }
      comm.sum(round_delta, 2);
      totals[0] += round_delta[0];
      totals[1] += round_delta[1];
    } catch (const std::exception& e) {
      if (comm.size() > 1) comm.abort_job(e.what());
      throw;
    }
    report(totals[0], totals[1], false);
    const bool stop_here = opt.stop != nullptr && opt.stop->load();
    if (comm.any(stop_here) && round + 1 < rounds) {
      stopped = true;
      break;
    }
  }
  try {
    wait_pending();
    if (comm.rank() == 0) update_index();
  } catch (const std::exception& e) {
    if (comm.size() > 1) comm.abort_job(e.what());
    throw;
  }
  const double loop_s = seconds_since(t_loop);
  report(totals[0], totals[1], true);

  std::int64_t all_new[1] = {samples_this_run};
  comm.sum(all_new, 1);
  sum.samples_this_run = all_new[0];
  sum.samples_per_s = loop_s > 0 ? static_cast<double>(all_new[0]) / loop_s : 0.0;
  sum.topologies_done = totals[0];
  if (stopped) {
    sum.interrupted = true;
    sum.samples = totals[1];
    sum.seconds = seconds_since(t_start);
    return sum;
  }

  // All chunks are done: rank 0 merges the parts into the canonical file.
  comm.barrier();
  if (comm.rank() == 0) {
    try {
      std::vector<std::filesystem::path> inputs;
      for (std::int64_t c = 0; c < n_chunks; ++c) inputs.push_back(parts / part_name(c));
      const MergeSummary m = merge_datasets(inputs, out, /*force=*/true);
      std::filesystem::remove_all(parts, ec);
      sum.samples = m.samples;
      sum.duplicates_dropped = m.duplicates_dropped;
      sum.content_hash = m.content_hash;
    } catch (const std::exception& e) {
      if (comm.size() > 1) comm.abort_job(e.what());
      throw;
    }
  }
  comm.barrier();
  sum.complete = true;
  sum.seconds = seconds_since(t_start);
  return sum;
}

}  // namespace pdma::generator
