// The trainer's MLP: dense layers y = act(W x + b) on column batches (one column per sample), batched forward and
// backward passes by Eigen matrix products, the binary cross-entropy on logits, and Adam(W).
// Templated on the scalar: float for training, double for the finite-difference gradient checks.
#pragma once

#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "pdma/infer/model.hpp"
#include "pdma/pinning/random.hpp"

namespace pdma::trainer {

using infer::Activation;

template <class T>
using Matrix = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic>;  // column-major
template <class T>
using Vector = Eigen::Matrix<T, Eigen::Dynamic, 1>;

/// Parameters of an MLP: W[l] is out x in, b[l] has out entries, act[l] the activation of layer l. The last layer's
/// activation is applied by the loss (sigmoid inside the BCE on logits) and by inference.
template <class T>
struct Mlp {
  std::vector<Matrix<T>> W;
  std::vector<Vector<T>> b;
  std::vector<Activation> act;

  Mlp() = default;
  /// in -> hidden[0] -> ... -> out; hidden layers use `hidden_act`, the last is sigmoid. He-uniform weights
  /// (limit sqrt(6 / fan_in)) drawn from Rng(derive_seed(seed, {layer})), zero biases.
  Mlp(int in, const std::vector<int>& hidden, int out, Activation hidden_act, std::uint64_t seed) {
    std::vector<int> sizes{in};
    sizes.insert(sizes.end(), hidden.begin(), hidden.end());
    sizes.push_back(out);
    for (std::size_t l = 0; l + 1 < sizes.size(); ++l) {
      pinning::Rng rng(pinning::derive_seed(seed, {0x57ull, l}));
      const double limit = std::sqrt(6.0 / sizes[l]);
      Matrix<T> w(sizes[l + 1], sizes[l]);
      for (Eigen::Index j = 0; j < w.cols(); ++j)
        for (Eigen::Index i = 0; i < w.rows(); ++i) w(i, j) = static_cast<T>((2.0 * rng.uniform01() - 1.0) * limit);
      W.push_back(std::move(w));
      b.push_back(Vector<T>::Zero(sizes[l + 1]));
      act.push_back(l + 2 == sizes.size() ? Activation::sigmoid : hidden_act);
    }
  }
  std::size_t layers() const noexcept { return W.size(); }
  int in() const { return static_cast<int>(W.front().cols()); }
  int out() const { return static_cast<int>(W.back().rows()); }
  /// Every parameter in one vector (W column-major then b, layer by layer): for tests and checksums.
  std::vector<T> flat() const {
    std::vector<T> v;
    for (std::size_t l = 0; l < W.size(); ++l) {
      v.insert(v.end(), W[l].data(), W[l].data() + W[l].size());
      v.insert(v.end(), b[l].data(), b[l].data() + b[l].size());
    }
    return v;
  }
};

/// Per-thread buffers of one forward/backward pass (resized on demand; reused across batches).
template <class T>
struct Workspace {
  std::vector<Matrix<T>> Z;   ///< pre-activations per layer (the last: logits)
  std::vector<Matrix<T>> A;   ///< activations per hidden layer
  Matrix<T> dZ, dA;
  std::vector<Matrix<T>> dW;  ///< gradients, same shapes as the parameters
  std::vector<Vector<T>> db;
};

template <class T>
inline T sigmoid(T z) {
  return z >= T(0) ? T(1) / (T(1) + std::exp(-z)) : std::exp(z) / (T(1) + std::exp(z));
}

/// Applies `a` elementwise in place.
template <class T>
void activate(Matrix<T>& m, Activation a) {
  switch (a) {
    case Activation::relu: m = m.cwiseMax(T(0)); break;
    case Activation::sigmoid: m = m.unaryExpr([](T z) { return sigmoid(z); }); break;
    case Activation::tanh: m = m.array().tanh().matrix(); break;
    case Activation::linear: break;
  }
}

/// d(act)/dz given z and act(z), times the upstream gradient g (in place into g).
template <class T>
void activation_backward(const Matrix<T>& z, const Matrix<T>& y, Activation a, Matrix<T>& g) {
  switch (a) {
    case Activation::relu: g = (z.array() > T(0)).select(g, T(0)); break;
    case Activation::sigmoid: g.array() *= y.array() * (T(1) - y.array()); break;
    case Activation::tanh: g.array() *= T(1) - y.array().square(); break;
    case Activation::linear: break;
  }
}

/// Forward pass of the columns of X (in x B): fills ws.Z (logits last) and ws.A.
template <class T>
void forward(const Mlp<T>& net, const Matrix<T>& X, Workspace<T>& ws) {
  const std::size_t L = net.layers();
  ws.Z.resize(L);
  ws.A.resize(L);
  for (std::size_t l = 0; l < L; ++l) {
    const Matrix<T>& in = l == 0 ? X : ws.A[l - 1];
    ws.Z[l].resize(net.W[l].rows(), X.cols());
    ws.Z[l].noalias() = net.W[l] * in;
    ws.Z[l].colwise() += net.b[l];
    if (l + 1 < L) {
      ws.A[l] = ws.Z[l];
      activate(ws.A[l], net.act[l]);
    }
  }
}

/// Binary cross-entropy on logits Z against targets Y in [0, 1] (same shape), summed and multiplied by `scale`
/// (e.g. 1 / (batch * N) for the mean): sum scale * [softplus(z) - y z]. Writes dLoss/dZ into dZ.
template <class T>
T bce_with_logits(const Matrix<T>& Z, const Matrix<T>& Y, T scale, Matrix<T>& dZ) {
  dZ.resize(Z.rows(), Z.cols());
  T loss = 0;
  for (Eigen::Index j = 0; j < Z.cols(); ++j)
    for (Eigen::Index i = 0; i < Z.rows(); ++i) {
      const T z = Z(i, j), y = Y(i, j);
      const T softplus = z > T(0) ? z + std::log1p(std::exp(-z)) : std::log1p(std::exp(z));
      loss += softplus - y * z;
      dZ(i, j) = scale * (sigmoid(z) - y);
    }
  return loss * scale;
}

/// Backward pass from dLoss/dlogits (ws.dZ on entry, consumed): fills ws.dW and ws.db (overwritten).
template <class T>
void backward(const Mlp<T>& net, const Matrix<T>& X, Workspace<T>& ws) {
  const std::size_t L = net.layers();
  ws.dW.resize(L);
  ws.db.resize(L);
  for (std::size_t l = L; l-- > 0;) {
    const Matrix<T>& in = l == 0 ? X : ws.A[l - 1];
    ws.dW[l].resize(net.W[l].rows(), net.W[l].cols());
    ws.dW[l].noalias() = ws.dZ * in.transpose();
    ws.db[l] = ws.dZ.rowwise().sum();
    if (l > 0) {
      ws.dA.resize(net.W[l].cols(), X.cols());
      ws.dA.noalias() = net.W[l].transpose() * ws.dZ;
      activation_backward(ws.Z[l - 1], ws.A[l - 1], net.act[l - 1], ws.dA);
      ws.dZ.swap(ws.dA);
    }
  }
}

/// Adam (Kingma & Ba 2015) with decoupled weight decay (AdamW, Loshchilov & Hutter 2019) on weights, not biases.
template <class T>
struct Adam {
  T beta1 = T(0.9), beta2 = T(0.999), eps = T(1e-8);
  std::vector<Matrix<T>> mW, vW;
  std::vector<Vector<T>> mb, vb;
  long long step = 0;

  explicit Adam(const Mlp<T>& net) {
    for (std::size_t l = 0; l < net.layers(); ++l) {
      mW.push_back(Matrix<T>::Zero(net.W[l].rows(), net.W[l].cols()));
      vW.push_back(mW.back());
      mb.push_back(Vector<T>::Zero(net.b[l].size()));
      vb.push_back(mb.back());
    }
  }
  /// One update with gradients dW, db at learning rate lr and decoupled weight decay wd.
  void update(Mlp<T>& net, const std::vector<Matrix<T>>& dW, const std::vector<Vector<T>>& db, T lr, T wd) {
    ++step;
    const T c1 = T(1) - std::pow(beta1, T(step)), c2 = T(1) - std::pow(beta2, T(step));
    const T b1 = beta1, b2 = beta2, e = eps;
    for (std::size_t l = 0; l < net.layers(); ++l) {
      mW[l] = b1 * mW[l] + (T(1) - b1) * dW[l];
      vW[l] = b2 * vW[l] + (T(1) - b2) * dW[l].cwiseAbs2();
      net.W[l].array() -= lr * (wd * net.W[l].array() +
                                (mW[l].array() / c1) / ((vW[l].array() / c2).sqrt() + e));
      mb[l] = b1 * mb[l] + (T(1) - b1) * db[l];
      vb[l] = b2 * vb[l] + (T(1) - b2) * db[l].cwiseAbs2();
      net.b[l].array() -= lr * (mb[l].array() / c1) / ((vb[l].array() / c2).sqrt() + e);
    }
  }
};

}  // namespace pdma::trainer
