// Batched evaluation of a network on a split (the validation and test metrics of train()).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include <omp.h>

#include "internal.hpp"

namespace pdma::trainer::detail {

int thread_count(int requested) { return requested > 0 ? requested : std::max(1, omp_get_max_threads()); }

/// Gathers standardised inputs and targets of samples idx[0..count) into the columns of X and Y; with `augment`,
/// each sample is first relabelled by augmentation_permutation(*augment, N, epoch, sample).
void gather(const TrainingData& data, const std::vector<float>& targets, const std::uint32_t* idx, std::size_t count,
            const std::vector<float>& mean, const std::vector<float>& inv_std, Matrix<float>& X, Matrix<float>& Y,
            const TrainerConfig* augment, int epoch) {
  const int d = data.input_size(), n = data.n_agents;
  X.resize(d, static_cast<Eigen::Index>(count));
  Y.resize(n, static_cast<Eigen::Index>(count));
  std::vector<float> relabelled;
  for (std::size_t j = 0; j < count; ++j) {
    const float* v = data.laplacian.data() + static_cast<std::size_t>(idx[j]) * d;
    const float* t = targets.data() + static_cast<std::size_t>(idx[j]) * n;
    float* y = Y.data() + j * n;
    const std::vector<int> pi = augment ? augmentation_permutation(*augment, n, epoch, idx[j]) : std::vector<int>{};
    if (!pi.empty()) {
      relabelled.resize(d);
      permute_sample(pi, v, t, relabelled.data(), y);
      v = relabelled.data();
    } else {
      std::copy_n(t, n, y);
    }
    float* x = X.data() + j * d;
    for (int i = 0; i < d; ++i) x[i] = (v[i] - mean[i]) * inv_std[i];
  }
}

/// Loss (against `targets`), exact-set and per-bit accuracy (against the labels) over `indices`.
Metrics evaluate_split(const Mlp<float>& net, const TrainingData& data, const std::vector<float>& targets,
                       const std::vector<std::uint32_t>& indices, const std::vector<float>& mean,
                       const std::vector<float>& inv_std, float threshold, int threads) {
  Metrics m;
  m.samples = indices.size();
  if (indices.empty()) return m;
  const int n = data.n_agents;
  const float logit_thr = std::log(threshold / (1.0f - threshold));
  constexpr std::size_t kChunk = 2048;
  const std::size_t chunks = (indices.size() + kChunk - 1) / kChunk;
  std::vector<Metrics> part(chunks);
#pragma omp parallel for schedule(static) num_threads(threads)
  for (std::int64_t c = 0; c < static_cast<std::int64_t>(chunks); ++c) {
    const std::size_t begin = c * kChunk, count = std::min(kChunk, indices.size() - begin);
    Matrix<float> X, Y, dZ;
    Workspace<float> ws;
    gather(data, targets, indices.data() + begin, count, mean, inv_std, X, Y);
    forward(net, X, ws);
    const Matrix<float>& Z = ws.Z.back();
    Metrics& p = part[c];
    p.loss = bce_with_logits<float>(Z, Y, 1.0f, dZ);
    for (std::size_t j = 0; j < count; ++j) {
      const std::uint8_t* label = data.pinning.data() + static_cast<std::size_t>(indices[begin + j]) * n;
      bool same = true;
      for (int i = 0; i < n; ++i) {
        const bool pred = Z(i, static_cast<Eigen::Index>(j)) >= logit_thr;
        const bool ok = pred == (label[i] != 0);
        p.bit += ok;
        same = same && ok;
      }
      p.exact += same;
    }
  }
  for (const auto& p : part) {
    m.loss += p.loss;
    m.exact += p.exact;
    m.bit += p.bit;
  }
  m.loss /= static_cast<double>(indices.size()) * n;
  m.exact /= static_cast<double>(indices.size());
  m.bit /= static_cast<double>(indices.size()) * n;
  return m;
}

nlohmann::json metrics_json(const Metrics& m) {
  return {{"samples", m.samples}, {"loss", m.loss}, {"exact_set_accuracy", m.exact}, {"bit_accuracy", m.bit}};
}

}  // namespace pdma::trainer::detail
