// Finite-difference checks (central differences, double precision) of every layer kind's backward pass and of the
// BCE-on-logits loss.
#include <gtest/gtest.h>

#include <cmath>

#include "pdma/trainer/network.hpp"

using namespace pdma::trainer;
using M = Matrix<double>;

namespace {

M random_matrix(Eigen::Index r, Eigen::Index c, pdma::pinning::Rng& rng, double scale = 1.0) {
  M m(r, c);
  for (Eigen::Index j = 0; j < c; ++j)
    for (Eigen::Index i = 0; i < r; ++i) m(i, j) = (2 * rng.uniform01() - 1) * scale;
  return m;
}

double loss_of(const Mlp<double>& net, const M& X, const M& Y) {
  Workspace<double> ws;
  forward(net, X, ws);
  M dZ;
  return bce_with_logits<double>(ws.Z.back(), Y, 1.0 / (Y.size()), dZ);
}

void check_network(Activation hidden_act, std::uint64_t seed) {
  pdma::pinning::Rng rng(seed);
  Mlp<double> net(6, {5, 4}, 3, hidden_act, seed);
  // Biases away from zero so that no ReLU input sits at its kink.
  for (auto& b : net.b)
    for (Eigen::Index i = 0; i < b.size(); ++i) b(i) = 0.3 * (2 * rng.uniform01() - 1);
  const M X = random_matrix(6, 7, rng, 2.0);
  M Y = random_matrix(3, 7, rng);
  Y = (Y.array() + 1.0) / 2.0;  // soft targets in [0, 1]
  Workspace<double> ws;
  forward(net, X, ws);
  (void)bce_with_logits<double>(ws.Z.back(), Y, 1.0 / Y.size(), ws.dZ);
  backward(net, X, ws);
  const double h = 1e-6;
  double worst = 0;
  for (std::size_t l = 0; l < net.layers(); ++l) {
    for (Eigen::Index k = 0; k < net.W[l].size(); ++k) {
      Mlp<double> p = net, m = net;
      p.W[l].data()[k] += h;
      m.W[l].data()[k] -= h;
      const double fd = (loss_of(p, X, Y) - loss_of(m, X, Y)) / (2 * h);
      const double an = ws.dW[l].data()[k];
      worst = std::max(worst, std::abs(fd - an) / std::max(1e-3, std::abs(fd) + std::abs(an)));
      EXPECT_NEAR(an, fd, 1e-7 + 1e-5 * std::abs(fd)) << "layer " << l << " weight " << k;
    }
    for (Eigen::Index k = 0; k < net.b[l].size(); ++k) {
      Mlp<double> p = net, m = net;
      p.b[l](k) += h;
      m.b[l](k) -= h;
      const double fd = (loss_of(p, X, Y) - loss_of(m, X, Y)) / (2 * h);
      EXPECT_NEAR(ws.db[l](k), fd, 1e-7 + 1e-5 * std::abs(fd)) << "layer " << l << " bias " << k;
    }
  }
  EXPECT_LT(worst, 1e-4);
}

}  // namespace

TEST(Gradients, DenseReluNetwork) { check_network(Activation::relu, 1); }
TEST(Gradients, DenseTanhNetwork) { check_network(Activation::tanh, 2); }
TEST(Gradients, DenseSigmoidNetwork) { check_network(Activation::sigmoid, 3); }
TEST(Gradients, DenseLinearNetwork) { check_network(Activation::linear, 4); }

TEST(Gradients, BceOnLogits) {
  pdma::pinning::Rng rng(9);
  const M Z = random_matrix(4, 5, rng, 6.0);
  M Y = (random_matrix(4, 5, rng).array() + 1.0) / 2.0;
  Y(0, 0) = 0.0;
  Y(1, 1) = 1.0;
  M dZ, tmp;
  const double scale = 0.37;
  const double loss = bce_with_logits<double>(Z, Y, scale, dZ);
  // Against the textbook definition -[y log s + (1 - y) log(1 - s)], s = sigmoid(z).
  double ref = 0;
  for (Eigen::Index k = 0; k < Z.size(); ++k) {
    const double s = 1 / (1 + std::exp(-Z.data()[k]));
    ref -= Y.data()[k] * std::log(s) + (1 - Y.data()[k]) * std::log(1 - s);
  }
  EXPECT_NEAR(loss, scale * ref, 1e-12 * std::abs(ref) + 1e-12);
  const double h = 1e-6;
  for (Eigen::Index k = 0; k < Z.size(); ++k) {
    M p = Z, m = Z;
    p.data()[k] += h;
    m.data()[k] -= h;
    const double fd = (bce_with_logits<double>(p, Y, scale, tmp) - bce_with_logits<double>(m, Y, scale, tmp)) / (2 * h);
    EXPECT_NEAR(dZ.data()[k], fd, 1e-8) << k;
  }
  // Large logits stay finite.
  M big(1, 2);
  big << 800.0, -800.0;
  M yb(1, 2);
  yb << 0.0, 1.0;
  EXPECT_NEAR(bce_with_logits<double>(big, yb, 1.0, tmp), 1600.0, 1e-9);
}

TEST(Adam, FirstStepMovesEachWeightByTheLearningRate) {
  // With bias correction the first Adam step is lr * g / (|g| + eps) = lr * sign(g).
  Mlp<double> net(2, {2}, 1, Activation::relu, 1);
  Adam<double> adam(net);
  std::vector<M> dW{M::Constant(2, 2, 0.5), M::Constant(1, 2, -2.0)};
  std::vector<Vector<double>> db{Vector<double>::Constant(2, 1.0), Vector<double>::Constant(1, -1.0)};
  const Mlp<double> before = net;
  adam.update(net, dW, db, 0.01, 0.0);
  EXPECT_NEAR(net.W[0](0, 0), before.W[0](0, 0) - 0.01, 1e-9);
  EXPECT_NEAR(net.W[1](0, 1), before.W[1](0, 1) + 0.01, 1e-9);
  EXPECT_NEAR(net.b[1](0), before.b[1](0) + 0.01, 1e-9);
}
