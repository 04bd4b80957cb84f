// Dataset files -> TrainingData, through the one home of the format (pdma::dataset).
#include <string>

#include "pdma/core/error.hpp"
#include "pdma/datafile/dataset.hpp"
#include "pdma/trainer/trainer.hpp"

namespace pdma::trainer {

void TrainingData::check() const {
  const std::size_t s = size();
  if (n_agents < 1) throw std::invalid_argument("training data: n_agents must be >= 1");
  if (laplacian.size() != s * static_cast<std::size_t>(input_size()) || pinning.size() != s * n_agents ||
      cardinality.size() != s || (!optimal.empty() && optimal.size() != s))
    throw std::invalid_argument("training data: column lengths disagree with " + std::to_string(s) + " samples");
}

void TrainingData::truncate(std::size_t count) {
  if (count >= size()) return;
  laplacian.resize(count * input_size());
  pinning.resize(count * n_agents);
  rate.resize(count);
  cardinality.resize(count);
  if (!optimal.empty()) optimal.resize(count);
}

TrainingData load_dataset(const std::filesystem::path& path, std::size_t max_samples) {
  dataset::DatasetReader reader(path);
  const dataset::Attributes& a = reader.attributes();
  if (!reader.complete())
    throw InputError(path.string() + ": attribute 'complete' is 0 — the dataset was not finished (resume it with "
                                     "pdma generate --resume)");
  std::int64_t s = reader.n_samples();
  if (max_samples > 0 && static_cast<std::int64_t>(max_samples) < s) s = static_cast<std::int64_t>(max_samples);
  if (s < 1) throw InputError(path.string() + ": the dataset holds no samples");
  TrainingData d;
  d.n_agents = reader.n_agents();
  d.params = a.rate_params();
  d.name = path.stem().string();
  d.hash = reader.content_hash();
  d.seed = a.seed;
  d.labeler = a.labeler;
  d.laplacian.resize(static_cast<std::size_t>(s) * d.input_size());
  d.pinning.resize(static_cast<std::size_t>(s) * d.n_agents);
  d.rate.resize(s);
  d.cardinality.resize(s);
  d.optimal.resize(s);
  reader.read_laplacian(0, s, d.laplacian.data());
  reader.read_pinning(0, s, d.pinning.data());
  reader.read_rate(0, s, d.rate.data());
  reader.read_cardinality(0, s, d.cardinality.data());
  reader.read_optimal(0, s, d.optimal.data());
  return d;
}

}  // namespace pdma::trainer
