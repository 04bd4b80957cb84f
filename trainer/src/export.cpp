// A trained network as a self-verifying model file (pdma/infer/model.hpp): layers, standardisation, test vectors and
// the record of the run. Nothing in it depends on timing or the thread count: same seed, same bytes.
#include <string>
#include <utility>
#include <vector>

#include "internal.hpp"
#include "pdma/core/sha256.hpp"
#include "pdma/core/version.hpp"

namespace pdma::trainer::detail {

infer::Model export_model(const Mlp<float>& net, const TrainingData& data, const TrainerConfig& config,
                          const Split& split, const std::vector<float>& targets, const std::vector<float>& mean,
                          const std::vector<float>& stdv, const std::vector<float>& inv_std,
                          const std::vector<EpochLog>& history, int best_epoch, const nlohmann::json& metrics) {
  const int n = data.n_agents, d = data.input_size();
  // Test vectors: evenly spaced samples of the held-out split (validation when there is no test split), with the
  // scores of this trainer's own batched forward pass.
  const std::vector<std::uint32_t>& pool = split.test.empty() ? split.validation : split.test;
  std::vector<infer::TestVector> tvs;
  const std::size_t k = std::min<std::size_t>(config.test_vectors, pool.size());
  {
    std::vector<std::uint32_t> pick;
    for (std::size_t i = 0; i < k; ++i) pick.push_back(pool[i * pool.size() / k]);
    Matrix<float> X, Y;
    Workspace<float> w;
    gather(data, targets, pick.data(), pick.size(), mean, inv_std, X, Y);
    forward(net, X, w);
    for (std::size_t j = 0; j < pick.size(); ++j) {
      infer::TestVector tv;
      const float* v = data.laplacian.data() + static_cast<std::size_t>(pick[j]) * d;
      tv.input.assign(v, v + d);
      for (int i = 0; i < n; ++i) tv.output.push_back(sigmoid(w.Z.back()(i, static_cast<Eigen::Index>(j))));
      tvs.push_back(std::move(tv));
    }
  }

  std::vector<infer::DenseLayer> layers;
  for (std::size_t l = 0; l < net.layers(); ++l) {
    infer::DenseLayer L;
    L.in = static_cast<int>(net.W[l].cols());
    L.out = static_cast<int>(net.W[l].rows());
    L.activation = net.act[l];
    L.weight.resize(static_cast<std::size_t>(L.in) * L.out);
    for (int o = 0; o < L.out; ++o)
      for (int i = 0; i < L.in; ++i) L.weight[static_cast<std::size_t>(o) * L.in + i] = net.W[l](o, i);
    L.bias.assign(net.b[l].data(), net.b[l].data() + L.out);
    layers.push_back(std::move(L));
  }
  // Test indices as a checksum so a user can tell whether two models held out the same graphs.
  Sha256 split_hash;
  split_hash.update(split.test.data(), split.test.size() * sizeof(std::uint32_t));
  // The model file holds nothing that depends on the run's timing or thread count: same seed, same bytes.
  nlohmann::json saved_config = config.to_json();
  saved_config.erase("threads");
  nlohmann::json training = {
      {"dataset", {{"name", data.name}, {"sha256", data.hash}, {"seed", data.seed}, {"labeler", data.labeler},
                   {"samples", data.size()}}},
      {"seed", config.seed},
      {"config", saved_config},
      {"split", {{"by", "unique_graph"},
                 {"seed", config.seed},
                 {"validation_fraction", config.validation_fraction},
                 {"test_fraction", config.test_fraction},
                 {"graphs", {{"train", split.graphs_train}, {"validation", split.graphs_validation},
                             {"test", split.graphs_test}}},
                 {"samples", {{"train", split.train.size()}, {"validation", split.validation.size()},
                              {"test", split.test.size()}}},
                 {"test_indices_sha256", split_hash.hex()}}},
      {"epochs_run", history.size()},
      {"best_epoch", best_epoch},
      {"metrics", metrics},
      {"pdma_version", kVersion}};
  return infer::Model(n, mean, stdv, std::move(layers), data.params, config.threshold, std::move(training),
                      std::move(tvs));
}

}  // namespace pdma::trainer::detail
