// The pinning MLP and its model file, format "pinning-mlp" version 1 (docs/formats.md, "Model file").
// A Model is immutable after construction: every const member is safe to call from any number of threads.
// Inputs are the vectorised Laplacian (pdma::pinning::vectorize_laplacian, N(N+1)/2 values); outputs are N pin
// scores in [0, 1]. Layer convention: y = act(W x + b), W stored out rows by in columns (row-major).
#pragma once

#include <cstddef>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "pdma/pinning/rate.hpp"

namespace pdma::infer {

inline constexpr std::string_view kModelFormat = "pinning-mlp";
inline constexpr int kModelFormatVersion = 1;
inline constexpr std::string_view kModelInput = "laplacian_upper_rowmajor";
/// Test vectors must be reproduced within kTestVectorTolerance * (1 + |expected|) per output.
inline constexpr double kTestVectorTolerance = 1e-5;

enum class Activation { relu, sigmoid, tanh, linear };

/// "relu", "sigmoid", "tanh", "linear".
std::string_view to_string(Activation a) noexcept;
/// Throws std::invalid_argument on an unknown name.
Activation parse_activation(std::string_view name);

/// Instruction set of forward()'s dense kernel, and of the certified decoder's inverses for a Decider on this
/// Model. The kernels do the same operations in the same order (no fused multiply-add), so their scores and
/// decisions are bit-identical; a wider one is only faster. `automatic` (what every Model starts with) takes the
/// widest this CPU runs: avx512, else avx2, else generic (the build's own flags; the only one off x86-64).
enum class ForwardKernel { automatic, generic, avx2, avx512 };

std::string_view to_string(ForwardKernel k) noexcept;
/// Whether this build and this CPU can run `k` (automatic and generic always).
bool forward_kernel_supported(ForwardKernel k) noexcept;

/// One dense layer: y = act(W x + b).
struct DenseLayer {
  int in = 0;
  int out = 0;
  Activation activation = Activation::relu;
  std::vector<float> weight;  ///< out * in values, row-major (row o holds the weights into output o)
  std::vector<float> bias;    ///< out values
};

/// A raw (unstandardised) input and the scores the producer of the file computed for it.
struct TestVector {
  std::vector<float> input;   ///< input_size values: a vectorised Laplacian
  std::vector<float> output;  ///< n_agents scores
};

class Model {
 public:
  /// Validates everything (sizes, chaining of layers, finiteness, std > 0, last layer sigmoid with N outputs) and
  /// throws std::invalid_argument naming the first problem. Test vectors are stored, not run (see verify()).
  Model(int n_agents, std::vector<float> mean, std::vector<float> std, std::vector<DenseLayer> layers,
        const pinning::RateParams& decision, float threshold = 0.5f,
        nlohmann::json training = nlohmann::json::object(), std::vector<TestVector> test_vectors = {});

  int n_agents() const noexcept { return n_; }
  int input_size() const noexcept { return input_size_; }
  /// The widest layer output (sizes the forward-pass scratch).
  int max_width() const noexcept { return max_width_; }
  const std::vector<float>& mean() const noexcept { return mean_; }
  const std::vector<float>& std() const noexcept { return std_; }
  const std::vector<DenseLayer>& layers() const noexcept { return layers_; }
  /// Gains and rho* the decisions are certified against (the dataset's).
  const pinning::RateParams& decision() const noexcept { return decision_; }
  /// Score threshold of the decoder (0.5 unless the file says otherwise).
  float threshold() const noexcept { return threshold_; }
  /// Free-form training metadata (dataset name and hash, seed, split, hyper-parameters, metrics).
  const nlohmann::json& training() const noexcept { return training_; }
  const std::vector<TestVector>& test_vectors() const noexcept { return test_vectors_; }
  /// Where the model was loaded from ("" when built in memory); used in error messages.
  const std::string& source() const noexcept { return source_; }
  void set_source(std::string source) { source_ = std::move(source); }
  /// Number of trainable parameters.
  std::size_t parameter_count() const noexcept;
  /// SHA-256 (hex) of the model's document without "sha256" (model_hash(model_to_json(*this))), computed once at
  /// construction: the "sha256" that save_model() writes.
  const std::string& hash() const noexcept { return hash_; }

  /// Floats of scratch forward() needs.
  std::size_t scratch_size() const noexcept { return static_cast<std::size_t>(2 * max_padded_ + 2 * max_in_); }
  /// One forward pass: `input` input_size raw values -> `output` n_agents scores. No allocation, no throw.
  /// Uses the packed layers (see PackedLayer): zero inputs and zero ReLU outputs are skipped, so a sparse
  /// Laplacian costs less than the dense product; equal to act(W x + b) up to float rounding.
  void forward(const float* input, float* output, float* scratch) const noexcept;
  /// Floats of scratch forward_batch() needs for `count` samples.
  std::size_t batch_scratch_size(std::size_t count) const noexcept {
    return count * static_cast<std::size_t>(input_size_ + 2 * max_width_);
  }
  /// `count` forward passes by matrix-matrix products: `inputs` count x input_size row-major -> `outputs`
  /// count x n_agents row-major. No allocation.
  void forward_batch(const float* inputs, std::size_t count, float* outputs, float* scratch) const noexcept;

  /// The dense kernel forward() runs (never automatic).
  ForwardKernel forward_kernel() const noexcept { return kernel_; }
  /// A copy whose forward() runs kernel `k` (to compare kernels, or to pin one); std::invalid_argument when
  /// !forward_kernel_supported(k).
  Model with_forward_kernel(ForwardKernel k) const;

  /// Largest deviation of the test vectors, max |got - expected| / (1 + |expected|) (0 without test vectors).
  double test_vector_error() const;

 private:
  int n_ = 0;
  int input_size_ = 0;
  int max_width_ = 0;
  std::vector<float> mean_, std_, inv_std_;
  std::vector<DenseLayer> layers_;
  /// A layer stored once for the single-sample forward pass: W transposed into column blocks of `block` outputs,
  /// w[(blk * in + k) * block + j] = W(blk * block + j, k) (zero past `out`), so that y_blk += x_k w_blk,k runs over
  /// contiguous memory with the block's accumulators in registers. Layer 0 has the input standardisation folded
  /// in: W' = W diag(1/std), b' = b - W' mean (computed in double), so it reads the raw (sparse) Laplacian.
  struct PackedLayer {
    int in = 0, out = 0, padded = 0, block = 0;
    Activation activation = Activation::relu;
    std::vector<float> w, b;  // b: `padded` values
  };
  std::vector<PackedLayer> packed_;
  int max_padded_ = 0, max_in_ = 0;
  ForwardKernel kernel_ = ForwardKernel::generic;
  // detail::DenseFn of src/kernels/dense.hpp (which must not include this header; pack() asserts they match).
  using DenseFn = void (*)(const float*, int, int, int, const float*, float*, float*, const float*, bool,
                           float*) noexcept;
  DenseFn dense_ = nullptr;
  void pack(ForwardKernel k);
  pinning::RateParams decision_;
  float threshold_ = 0.5f;
  nlohmann::json training_;
  std::vector<TestVector> test_vectors_;
  std::string source_;
  std::string hash_;
};

/// What load_model() verifies beyond the schema (shapes and finiteness are always checked).
struct LoadOptions {
  bool verify_hash = true;          ///< refuse a file whose "sha256" disagrees with its content
  bool run_test_vectors = true;     ///< re-run "test_vectors" at kTestVectorTolerance
  int expected_agents = 0;          ///< > 0: refuse a model for another N
};

/// Reads and fully verifies a model file. Every problem is a pdma::InputError naming the file, the field and
/// what was expected (a missing key, a wrong shape, a non-finite weight, a bad hash, failing test vectors, ...).
Model load_model(const std::filesystem::path& path, const LoadOptions& options = {});
/// Same from an already parsed document; `source` names it in messages.
Model parse_model(const nlohmann::json& doc, std::string_view source, const LoadOptions& options = {});

/// The model as a format-v1 document, "sha256" included.
nlohmann::json model_to_json(const Model& model);
/// Writes model_to_json() to `path` (one top-level key per line), atomically (temp file + rename).
void save_model(const Model& model, const std::filesystem::path& path);

/// The hash a model document carries: SHA-256 (hex) of doc.dump() with the "sha256" key removed, i.e. the
/// compact JSON text with object keys sorted, no whitespace, UTF-8 strings, numbers in shortest round-trip form.
std::string model_hash(const nlohmann::json& doc);

/// The float as the shortest decimal that reads back to the same float, as a double (keeps model files short).
double short_float(float x);

}  // namespace pdma::infer
