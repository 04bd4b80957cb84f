// Helpers shared by the infer tests: random models and a plain reference forward pass in double precision.
#pragma once

#include <cmath>
#include <vector>

#include "pdma/infer/model.hpp"
#include "pdma/pinning/random.hpp"

namespace pdma::test {

/// A model with random weights (uniform in +-1/sqrt(in)) and test vectors computed by the library itself.
inline infer::Model random_model(int n, const std::vector<int>& hidden, std::uint64_t seed) {
  pinning::Rng rng(seed);
  const int d = n * (n + 1) / 2;
  std::vector<float> mean(d), stdv(d);
  for (int i = 0; i < d; ++i) {
    mean[i] = static_cast<float>(rng.uniform01() - 0.5);
    stdv[i] = static_cast<float>(0.5 + rng.uniform01());
  }
  std::vector<infer::DenseLayer> layers;
  int prev = d;
  std::vector<int> sizes = hidden;
  sizes.push_back(n);
  for (std::size_t l = 0; l < sizes.size(); ++l) {
    infer::DenseLayer L;
    L.in = prev;
    L.out = sizes[l];
    L.activation = l + 1 == sizes.size() ? infer::Activation::sigmoid : infer::Activation::relu;
    const double a = 2.0 / std::sqrt(double(prev));
    for (int k = 0; k < L.in * L.out; ++k) L.weight.push_back(static_cast<float>((rng.uniform01() * 2 - 1) * a));
    for (int k = 0; k < L.out; ++k) L.bias.push_back(static_cast<float>(rng.uniform01() - 0.5));
    prev = L.out;
    layers.push_back(std::move(L));
  }
  infer::Model probe(n, mean, stdv, layers, {});
  std::vector<infer::TestVector> tvs(2);
  std::vector<float> scratch(probe.scratch_size());
  for (auto& tv : tvs) {
    for (int i = 0; i < d; ++i) tv.input.push_back(static_cast<float>(std::floor(rng.uniform01() * 3) - 1));
    tv.output.resize(n);
    probe.forward(tv.input.data(), tv.output.data(), scratch.data());
  }
  return infer::Model(n, mean, stdv, layers, {}, 0.5f, {{"note", "random test model"}}, tvs);
}

/// y = act(W x + b) layer by layer in double precision with plain loops.
inline std::vector<double> reference_forward(const infer::Model& m, const std::vector<float>& input) {
  std::vector<double> h(input.size());
  for (std::size_t i = 0; i < input.size(); ++i) h[i] = (double(input[i]) - m.mean()[i]) / m.std()[i];
  for (const auto& L : m.layers()) {
    std::vector<double> z(L.out);
    for (int o = 0; o < L.out; ++o) {
      double s = L.bias[o];
      for (int i = 0; i < L.in; ++i) s += double(L.weight[static_cast<std::size_t>(o) * L.in + i]) * h[i];
      switch (L.activation) {
        case infer::Activation::relu: z[o] = s > 0 ? s : 0; break;
        case infer::Activation::sigmoid: z[o] = 1.0 / (1.0 + std::exp(-s)); break;
        case infer::Activation::tanh: z[o] = std::tanh(s); break;
        case infer::Activation::linear: z[o] = s; break;
      }
    }
    h = std::move(z);
  }
  return h;
}

}  // namespace pdma::test
