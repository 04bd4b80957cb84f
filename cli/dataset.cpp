// `pdma dataset info|check|merge`: inspect, validate and merge dataset files (HDF5, format v1).
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "command.hpp"
#include "pdma/core/error.hpp"
#include "pdma/datafile/dataset.hpp"
#include "pdma/generator/generate.hpp"
#include "pdma/generator/inspect.hpp"

// A named namespace, not an anonymous one: the pdma target is a unity build (cli/CMakeLists.txt).
namespace pdma::cli::dataset_cmd {

using pdma::dataset::DatasetReader;

void info(const std::string& file, bool json) {
  const DatasetReader r(file);
  const pdma::generator::DatasetStats s = pdma::generator::compute_stats(r);
  const nlohmann::json j = pdma::generator::stats_to_json(r, s);
  if (json) {
    std::cout << j.dump() << "\n";
    return;
  }
  const auto& a = r.attributes();
  std::cout << file << ": pinning dataset, format v" << a.format_version << (a.complete ? ", complete" : ", INCOMPLETE")
            << "\n";
  std::cout << "  agents N          " << a.n_agents << "\n";
  // Provenance a file written by another tool may not carry is printed as "unknown".
  const auto known = [&a](const char* name, const auto& v) {
    std::ostringstream os;
    if (a.known(name)) os << v;
    else os << "unknown";
    return os.str();
  };
  std::cout << "  topology          " << known("topology_model", a.topology_model);
  if (a.ws_k) std::cout << " k=" << *a.ws_k << " p=" << *a.ws_p;
  if (a.er_p) std::cout << " p=" << *a.er_p;
  if (a.ba_m) std::cout << " m=" << *a.ba_m;
  std::cout << "\n  base topologies   " << (r.has_column("topology_id") ? std::to_string(s.topologies) : "unknown")
            << " of " << known("n_topologies", a.n_topologies)
            << (a.include_disconnected ? " (paths include their first disconnected graph)" : "") << "\n";
  char buf[160];
  std::snprintf(buf, sizeof buf, "%lld (%.2f per topology, up to %lld links removed)%s",
                static_cast<long long>(s.samples),
                s.topologies > 0 ? static_cast<double>(s.samples) / static_cast<double>(s.topologies) : 0.0,
                static_cast<long long>(s.max_removed_links), a.dedupe ? ", deduplicated" : "");
  std::cout << "  samples           " << buf << "\n";
  std::cout << "  labels            " << known("labeler", a.labeler) << ", Gc=" << a.control_gain << " C=" << a.pinning_gain
            << " rho*=" << a.rho_star << "; optimal "
            << (r.has_column("optimal") ? std::to_string(s.optimal) : "unknown") << ", feasible " << s.feasible << "\n";
  std::snprintf(buf, sizeof buf, "min %.4f  mean %.4f  max %.4f", s.rate_min, s.rate_mean, s.rate_max);
  std::cout << "  rate (1/s)        " << buf << "\n";
  std::cout << "  seed              " << known("seed", a.seed) << "\n";
  std::cout << "  created           " << known("created_utc", a.created_utc) << " by "
            << (a.known("pdma_version") ? "pdma " + a.pdma_version : "an unknown tool") << "\n";
  std::cout << "  content sha256    " << s.content_hash << "\n";
  std::cout << "  cardinality       ";
  for (std::size_t k = 0; k < s.cardinality_histogram.size(); ++k)
    if (s.cardinality_histogram[k] > 0) {
      std::snprintf(buf, sizeof buf, "%zu:%lld (%.1f%%)  ", k, static_cast<long long>(s.cardinality_histogram[k]),
                    100.0 * static_cast<double>(s.cardinality_histogram[k]) / static_cast<double>(s.samples));
      std::cout << buf;
    }
  std::cout << "\n  pinned how often  ";
  for (std::size_t i = 0; i < s.pin_counts.size(); ++i) {
    std::snprintf(buf, sizeof buf, "DG%zu:%.1f%%  ", i + 1,
                  s.samples > 0 ? 100.0 * static_cast<double>(s.pin_counts[i]) / static_cast<double>(s.samples) : 0.0);
    std::cout << buf;
    if (i % 10 == 9 && i + 1 < s.pin_counts.size()) std::cout << "\n                    ";
  }
  std::cout << "\n";
}

void check(const std::string& file, std::int64_t sample, std::uint64_t seed, bool json) {
  const DatasetReader r(file);
  const pdma::generator::CheckReport rep = pdma::generator::check_dataset(r, sample, seed);
  if (json) {
    std::cout << nlohmann::json{{"file", file},
                                {"ok", rep.ok()},
                                {"samples", rep.samples},
                                {"complete", rep.complete},
                                {"bad_rows", rep.bad_rows},
                                {"relabelled", rep.relabelled},
                                {"label_mismatches", rep.label_mismatches},
                                {"rate_mismatches", rep.rate_mismatches},
                                {"tie_differences", rep.tie_differences},
                                {"problems", rep.problems}}
                     .dump()
              << "\n";
  } else {
    std::cout << file << ": " << rep.samples << " samples, schema ok; " << rep.bad_rows << " bad rows; "
              << rep.relabelled << " labels re-derived, " << rep.label_mismatches << " mismatches, "
              << rep.rate_mismatches << " rate mismatches, " << rep.tie_differences << " equal-rate ties\n";
    for (const auto& p : rep.problems) std::cout << "  problem: " << p << "\n";
    std::cout << (rep.ok() ? "OK\n" : "FAILED\n");
  }
  if (!rep.ok()) pdma::cli::set_exit_code(1);
}

void merge(const std::vector<std::string>& inputs, const std::string& out, bool force) {
  std::vector<std::filesystem::path> files;
  for (const auto& in : inputs) {
    std::error_code ec;
    if (std::filesystem::is_directory(in, ec)) {
      const auto parts = pdma::generator::list_parts(in);
      if (parts.empty()) throw pdma::InputError(in + ": a directory without part-*.h5 files");
      files.insert(files.end(), parts.begin(), parts.end());
    } else {
      files.emplace_back(in);
    }
  }
  const pdma::generator::MergeSummary s = pdma::generator::merge_datasets(files, out, force);
  std::cout << nlohmann::json{{"out", out},
                              {"inputs", s.inputs},
                              {"samples", s.samples},
                              {"duplicates_dropped", s.duplicates_dropped},
                              {"content_hash", s.content_hash}}
                   .dump()
            << "\n";
}

struct DatasetArgs {
  std::string file;
  bool json = false;
  std::int64_t sample = 100;
  std::uint64_t seed = 1;
  std::vector<std::string> inputs;
  std::string out;
  bool force = false;
};

const pdma::cli::Registration reg{"dataset", [](CLI::App& app) {
  auto a = std::make_shared<DatasetArgs>();
  auto* sub = app.add_subcommand("dataset", "Inspect, check and merge dataset files (HDF5, format v1)");
  sub->require_subcommand(1);

  auto* inf = sub->add_subcommand("info", "attributes, counts, cardinality histogram, how often each agent is pinned");
  inf->add_option("file", a->file, "dataset file")->required();
  inf->add_flag("--json", a->json, "one JSON object instead of text");
  inf->callback([a] { info(a->file, a->json); });

  auto* chk = sub->add_subcommand("check", "schema, every Laplacian and path, and K random labels re-derived with "
                                           "the exact solver; exit 1 on any mismatch");
  chk->add_option("file", a->file, "dataset file")->required();
  chk->add_option("--sample", a->sample, "labels to re-derive (default 100)")->check(CLI::NonNegativeNumber);
  chk->add_option("--seed", a->seed, "seed that picks the sampled rows (default 1)");
  chk->add_flag("--json", a->json, "one JSON object instead of text");
  chk->callback([a] { check(a->file, a->sample, a->seed, a->json); });

  auto* mrg = sub->add_subcommand("merge", "merge shards (part files or .parts directories) of one config into one "
                                           "complete file");
  mrg->add_option("inputs", a->inputs, "shard files or directories of part-*.h5 files")->required();
  mrg->add_option("--out", a->out, "merged dataset file")->required();
  mrg->add_flag("--force", a->force, "overwrite --out if it exists");
  mrg->callback([a] { merge(a->inputs, a->out, a->force); });
}};

}  // namespace pdma::cli::dataset_cmd
