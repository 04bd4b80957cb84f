// Model construction, forward passes, and the format-v1 reader/writer.
#include "pdma/infer/model.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <type_traits>

#include <Eigen/Core>

#include "kernels/dense.hpp"
#include "pdma/core/error.hpp"
#include "pdma/core/json_canonical.hpp"
#include "pdma/core/json_reader.hpp"
#include "pdma/core/sha256.hpp"
#include "pdma/pinning/graph.hpp"

namespace pdma::infer {
namespace {

// The model as a format-v1 document without "sha256" (what the hash covers); defined with model_to_json.
nlohmann::json document_without_hash(const Model& m);

using RowMatrixMap = Eigen::Map<const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>;

inline float sigmoid(float z) noexcept {
  if (z >= 0.0f) return 1.0f / (1.0f + std::exp(-z));
  const float e = std::exp(z);
  return e / (1.0f + e);
}

void activate(float* v, std::size_t n, Activation a) noexcept {
  switch (a) {
    case Activation::relu:
      for (std::size_t i = 0; i < n; ++i) v[i] = v[i] > 0.0f ? v[i] : 0.0f;
      break;
    case Activation::sigmoid:
      for (std::size_t i = 0; i < n; ++i) v[i] = sigmoid(v[i]);
      break;
    case Activation::tanh:
      for (std::size_t i = 0; i < n; ++i) v[i] = std::tanh(v[i]);
      break;
    case Activation::linear:
      break;
  }
}

std::string str(double x) {
  std::ostringstream s;
  s.precision(9);
  s << x;
  return s.str();
}

}  // namespace

std::string_view to_string(Activation a) noexcept {
  switch (a) {
    case Activation::relu: return "relu";
    case Activation::sigmoid: return "sigmoid";
    case Activation::tanh: return "tanh";
    case Activation::linear: return "linear";
  }
  return "?";
}

Activation parse_activation(std::string_view name) {
  if (name == "relu") return Activation::relu;
  if (name == "sigmoid") return Activation::sigmoid;
  if (name == "tanh") return Activation::tanh;
  if (name == "linear") return Activation::linear;
  throw std::invalid_argument("unknown activation '" + std::string(name) +
                              "' (expected relu, sigmoid, tanh or linear)");
}

double short_float(float x) {
  char buf[64];
  auto r = std::to_chars(buf, buf + sizeof buf, x);
  *r.ptr = '\0';
  return std::strtod(buf, nullptr);
}

Model::Model(int n_agents, std::vector<float> mean, std::vector<float> std, std::vector<DenseLayer> layers,
             const pinning::RateParams& decision, float threshold, nlohmann::json training,
             std::vector<TestVector> test_vectors)
    : n_(n_agents), mean_(std::move(mean)), std_(std::move(std)), layers_(std::move(layers)), decision_(decision),
      threshold_(threshold), training_(std::move(training)), test_vectors_(std::move(test_vectors)) {
  auto bad = [](const std::string& what) { throw std::invalid_argument("model: " + what); };
  if (n_ < 1 || n_ > pinning::Graph::kMaxAgents) bad("n_agents " + std::to_string(n_) + " is out of range");
  input_size_ = pinning::laplacian_vector_size(n_);
  if (mean_.size() != static_cast<std::size_t>(input_size_) || std_.size() != mean_.size())
    bad("normalization needs " + std::to_string(input_size_) + " mean and std values (N(N+1)/2 for N = " +
        std::to_string(n_) + "), got " + std::to_string(mean_.size()) + " and " + std::to_string(std_.size()));
  inv_std_.resize(std_.size());
  for (std::size_t i = 0; i < std_.size(); ++i) {
    if (!std::isfinite(mean_[i])) bad("normalization.mean[" + std::to_string(i) + "] is not finite");
    if (!std::isfinite(std_[i]) || !(std_[i] > 0.0f))
      bad("normalization.std[" + std::to_string(i) + "] must be finite and > 0");
    inv_std_[i] = 1.0f / std_[i];
  }
  if (!(threshold_ > 0.0f && threshold_ < 1.0f)) bad("decision threshold must lie in (0, 1)");
  if (layers_.empty()) bad("needs at least one layer");
  int prev = input_size_;
  max_width_ = 0;
  for (std::size_t l = 0; l < layers_.size(); ++l) {
    const DenseLayer& L = layers_[l];
    const std::string name = "layers[" + std::to_string(l) + "]";
    if (L.in != prev)
      bad(name + ".in is " + std::to_string(L.in) + ", expected " + std::to_string(prev) +
          (l == 0 ? " (input_size)" : " (the previous layer's out)"));
    if (L.out < 1) bad(name + ".out must be >= 1");
    if (L.weight.size() != static_cast<std::size_t>(L.in) * L.out)
      bad(name + ".weight has " + std::to_string(L.weight.size()) + " values, expected out x in = " +
          std::to_string(L.out) + " x " + std::to_string(L.in));
    if (L.bias.size() != static_cast<std::size_t>(L.out))
      bad(name + ".bias has " + std::to_string(L.bias.size()) + " values, expected " + std::to_string(L.out));
    for (std::size_t i = 0; i < L.weight.size(); ++i)
      if (!std::isfinite(L.weight[i]))
        bad(name + ".weight[" + std::to_string(i / L.in) + "][" + std::to_string(i % L.in) + "] is not finite");
    for (std::size_t i = 0; i < L.bias.size(); ++i)
      if (!std::isfinite(L.bias[i])) bad(name + ".bias[" + std::to_string(i) + "] is not finite");
    max_width_ = std::max(max_width_, L.out);
    prev = L.out;
  }
  if (prev != n_) bad("the last layer has " + std::to_string(prev) + " outputs, expected n_agents = " + std::to_string(n_));
  if (layers_.back().activation != Activation::sigmoid) bad("the last layer's activation must be sigmoid (pin scores)");
  pack(ForwardKernel::automatic);
  if (!training_.is_object()) bad("training must be a JSON object");
  for (std::size_t t = 0; t < test_vectors_.size(); ++t) {
    const std::string name = "test_vectors[" + std::to_string(t) + "]";
    if (test_vectors_[t].input.size() != static_cast<std::size_t>(input_size_))
      bad(name + ".input has " + std::to_string(test_vectors_[t].input.size()) + " values, expected " +
          std::to_string(input_size_));
    if (test_vectors_[t].output.size() != static_cast<std::size_t>(n_))
      bad(name + ".output has " + std::to_string(test_vectors_[t].output.size()) + " values, expected " +
          std::to_string(n_));
  }
  hash_ = model_hash(document_without_hash(*this));
}

std::size_t Model::parameter_count() const noexcept {
  std::size_t n = 0;
  for (const auto& L : layers_) n += L.weight.size() + L.bias.size();
  return n;
}

namespace {

/// Output block width: 8 or 16 for narrow layers (the output layer), else the kernel's wide block (its 8 vector
/// accumulators fill 8 registers, with room left for the weight loads).
int block_for(int out, int wide_block) noexcept { return out <= 8 ? 8 : out <= 16 ? 16 : wide_block; }

bool cpu_has(ForwardKernel k) noexcept {
#if defined(PDMA_INFER_X86_KERNELS)
  // libgcc's check includes the operating system's support of the wider register state (XGETBV).
  switch (k) {
    case ForwardKernel::avx2: return __builtin_cpu_supports("avx2");
    case ForwardKernel::avx512: return __builtin_cpu_supports("avx512f");
    default: return true;
  }
#else
  return k == ForwardKernel::automatic || k == ForwardKernel::generic;
#endif
}

ForwardKernel resolve(ForwardKernel k) noexcept {
  if (k != ForwardKernel::automatic) return k;
  if (cpu_has(ForwardKernel::avx512)) return ForwardKernel::avx512;
  if (cpu_has(ForwardKernel::avx2)) return ForwardKernel::avx2;
  return ForwardKernel::generic;
}

detail::DenseKernel kernel_of(ForwardKernel k) noexcept {
  switch (k) {
#if defined(PDMA_INFER_X86_KERNELS)
    case ForwardKernel::avx2: return detail::dense_avx2();
    case ForwardKernel::avx512: return detail::dense_avx512();
#endif
    default: return detail::dense_generic();
  }
}

}  // namespace

std::string_view to_string(ForwardKernel k) noexcept {
  switch (k) {
    case ForwardKernel::automatic: return "automatic";
    case ForwardKernel::generic: return "generic";
    case ForwardKernel::avx2: return "avx2";
    case ForwardKernel::avx512: return "avx512";
  }
  return "?";
}

bool forward_kernel_supported(ForwardKernel k) noexcept { return cpu_has(k); }

Model Model::with_forward_kernel(ForwardKernel k) const {
  if (!forward_kernel_supported(k))
    throw std::invalid_argument("forward kernel " + std::string(to_string(k)) +
                                ": not supported by this build or this CPU");
  Model copy = *this;
  copy.pack(k);
  return copy;
}

void Model::pack(ForwardKernel k) {
  static_assert(std::is_same_v<DenseFn, detail::DenseFn>, "Model::DenseFn must match kernels/dense.hpp");
  kernel_ = resolve(k);
  dense_ = kernel_of(kernel_).run;
  const int wide_block = kernel_of(kernel_).wide_block;
  packed_.clear();
  packed_.reserve(layers_.size());
  max_padded_ = 0;
  max_in_ = 0;
  for (std::size_t l = 0; l < layers_.size(); ++l) {
    const DenseLayer& L = layers_[l];
    PackedLayer P;
    P.in = L.in;
    P.out = L.out;
    P.block = block_for(L.out, wide_block);
    P.padded = (L.out + P.block - 1) / P.block * P.block;
    P.activation = L.activation;
    P.w.assign(static_cast<std::size_t>(P.padded) * L.in, 0.0f);
    P.b.assign(P.padded, 0.0f);
    for (int o = 0; o < L.out; ++o) {
      const int blk = o / P.block, j = o % P.block;
      double bias = L.bias[o];
      for (int k = 0; k < L.in; ++k) {
        double wk = L.weight[static_cast<std::size_t>(o) * L.in + k];
        if (l == 0) {
          wk /= static_cast<double>(std_[k]);
          bias -= wk * static_cast<double>(mean_[k]);
        }
        P.w[(static_cast<std::size_t>(blk) * L.in + k) * P.block + j] = static_cast<float>(wk);
      }
      P.b[o] = static_cast<float>(bias);
    }
    max_padded_ = std::max(max_padded_, P.padded);
    max_in_ = std::max(max_in_, L.in);
    packed_.push_back(std::move(P));
  }
}

void Model::forward(const float* input, float* output, float* scratch) const noexcept {
  float* a = scratch;
  float* b = a + max_padded_;
  float* nzv = b + max_padded_;
  float* nzo = nzv + max_in_;
  const float* cur = input;
  for (std::size_t l = 0; l < packed_.size(); ++l) {
    const PackedLayer& P = packed_[l];
    float* dst = cur == a ? b : a;
    const bool relu = P.activation == Activation::relu;
    dense_(P.w.data(), P.in, P.padded / P.block, P.block, cur, nzv, nzo, P.b.data(), relu, dst);
    if (!relu) activate(dst, static_cast<std::size_t>(P.out), P.activation);
    cur = dst;
  }
  for (int i = 0; i < n_; ++i) output[i] = cur[i];
}

void Model::forward_batch(const float* inputs, std::size_t count, float* outputs, float* scratch) const noexcept {
  if (count == 0) return;
  const Eigen::Index c = static_cast<Eigen::Index>(count);
  float* x = scratch;
  float* a = x + count * input_size_;
  float* b = a + count * max_width_;
  // Column-major views: one column per sample (a row-major count x k array is a column-major k x count one).
  Eigen::Map<Eigen::MatrixXf> X(x, input_size_, c);
  X = (Eigen::Map<const Eigen::MatrixXf>(inputs, input_size_, c).colwise() -
       Eigen::Map<const Eigen::VectorXf>(mean_.data(), input_size_))
          .array()
          .colwise() *
      Eigen::Map<const Eigen::ArrayXf>(inv_std_.data(), input_size_);
  const float* cur = x;
  for (std::size_t l = 0; l < layers_.size(); ++l) {
    const DenseLayer& L = layers_[l];
    float* dst = l + 1 == layers_.size() ? outputs : (cur == a ? b : a);
    Eigen::Map<Eigen::MatrixXf> Y(dst, L.out, c);
    Y.colwise() = Eigen::Map<const Eigen::VectorXf>(L.bias.data(), L.out);
    Y.noalias() += RowMatrixMap(L.weight.data(), L.out, L.in) * Eigen::Map<const Eigen::MatrixXf>(cur, L.in, c);
    activate(dst, static_cast<std::size_t>(L.out) * count, L.activation);
    cur = dst;
  }
}

double Model::test_vector_error() const {
  std::vector<float> scratch(scratch_size()), out(n_);
  double worst = 0.0;
  for (const auto& tv : test_vectors_) {
    forward(tv.input.data(), out.data(), scratch.data());
    for (int i = 0; i < n_; ++i)
      worst = std::max(worst, std::abs(double(out[i]) - tv.output[i]) / (1.0 + std::abs(double(tv.output[i]))));
  }
  return worst;
}

// ---------------------------------------------------------------------------------------------------------------
// Reading

namespace {

// The hash that pdma wrote before 2026-12-24: the same document through nlohmann-json's dump(), whose Grisu2 number
// printer writes some doubles with more digits than the shortest (-0.12247918000000001). Still accepted on loading
// so that older model files keep working; never written.
std::string legacy_model_hash(const nlohmann::json& doc) {
  nlohmann::json copy = doc;
  if (copy.is_object()) copy.erase("sha256");
  return sha256_hex(copy.dump());
}

}  // namespace

std::string model_hash(const nlohmann::json& doc) {
  if (!doc.is_object()) return sha256_hex(io::canonical_json(doc));
  nlohmann::json copy = doc;
  copy.erase("sha256");
  return sha256_hex(io::canonical_json(copy));
}

namespace {

std::vector<float> read_floats(io::ObjectReader& r, std::string_view key, std::size_t expected) {
  const std::string fld = r.field(key);
  const auto values = r.get<std::vector<double>>(key);
  if (values.size() != expected)
    throw InputError(io::field_error(r.source(), fld, "expected " + std::to_string(expected) + " values, got " +
                                                          std::to_string(values.size())));
  std::vector<float> out(values.size());
  for (std::size_t i = 0; i < values.size(); ++i) {
    out[i] = static_cast<float>(values[i]);
    if (!std::isfinite(out[i]))
      throw InputError(io::field_error(r.source(), fld + "[" + std::to_string(i) + "]",
                                       "value " + str(values[i]) + " does not fit a finite float"));
  }
  return out;
}

}  // namespace

Model parse_model(const nlohmann::json& doc, std::string_view source_view, const LoadOptions& options) {
  const std::string source(source_view);
  io::ObjectReader r(doc, source);
  const auto format = r.get<std::string>("format");
  if (format != kModelFormat)
    r.fail("format", "expected \"" + std::string(kModelFormat) + "\", got \"" + format + "\" (not a pdma model file)");
  const auto version = r.get<int>("format_version");
  if (version != kModelFormatVersion)
    r.fail("format_version", "this pdma reads version " + std::to_string(kModelFormatVersion) + ", the file is version " +
                                 std::to_string(version));
  const int n = r.get<int>("n_agents");
  if (n < 1 || n > pinning::Graph::kMaxAgents)
    r.fail("n_agents", "expected 1.." + std::to_string(pinning::Graph::kMaxAgents) + ", got " + std::to_string(n));
  if (options.expected_agents > 0 && n != options.expected_agents)
    r.fail("n_agents", "the model is for N = " + std::to_string(n) + " agents, expected N = " +
                           std::to_string(options.expected_agents));
  const auto input = r.get<std::string>("input");
  if (input != kModelInput) r.fail("input", "expected \"" + std::string(kModelInput) + "\", got \"" + input + "\"");
  const int d = pinning::laplacian_vector_size(n);
  const int input_size = r.get<int>("input_size");
  if (input_size != d)
    r.fail("input_size", "expected N(N+1)/2 = " + std::to_string(d) + " for N = " + std::to_string(n) + ", got " +
                             std::to_string(input_size));

  io::ObjectReader norm = r.object("normalization");
  auto mean = read_floats(norm, "mean", d);
  auto stdv = read_floats(norm, "std", d);
  for (int i = 0; i < d; ++i)
    if (!(stdv[i] > 0.0f)) norm.fail("std", "entry " + std::to_string(i) + " is " + str(stdv[i]) + ", expected > 0");
  norm.finish();

  const nlohmann::json& jl = r.at("layers");
  if (!jl.is_array() || jl.empty())
    throw InputError(io::field_error(source, "layers", "expected a non-empty array of layers"));
  std::vector<DenseLayer> layers;
  int prev = d;
  for (std::size_t l = 0; l < jl.size(); ++l) {
    io::ObjectReader lr(jl[l], source, "layers[" + std::to_string(l) + "]");
    DenseLayer L;
    const auto type = lr.get<std::string>("type");
    if (type != "dense") lr.fail("type", "expected \"dense\", got \"" + type + "\"");
    L.in = lr.get<int>("in");
    L.out = lr.get<int>("out");
    if (L.in != prev)
      lr.fail("in", "expected " + std::to_string(prev) + (l == 0 ? " (input_size)" : " (the previous layer's out)") +
                        ", got " + std::to_string(L.in));
    if (L.out < 1 || L.out > 1 << 16) lr.fail("out", "expected 1..65536, got " + std::to_string(L.out));
    if (l + 1 == jl.size() && L.out != n)
      lr.fail("out", "the last layer must have n_agents = " + std::to_string(n) + " outputs, got " +
                         std::to_string(L.out));
    try {
      L.activation = parse_activation(lr.get<std::string>("activation"));
    } catch (const std::invalid_argument& e) {
      lr.fail("activation", e.what());
    }
    if (l + 1 == jl.size() && L.activation != Activation::sigmoid)
      lr.fail("activation", "the last layer must be \"sigmoid\" (scores in [0, 1])");
    const nlohmann::json& jw = lr.at("weight");
    const std::string wf = lr.field("weight");
    if (!jw.is_array() || jw.size() != static_cast<std::size_t>(L.out))
      throw InputError(io::field_error(source, wf, "expected " + std::to_string(L.out) + " rows (out) of " +
                                                       std::to_string(L.in) + " values (in), got " +
                                                       (jw.is_array() ? std::to_string(jw.size()) + " rows"
                                                                      : io::json_type_name(jw))));
    // Every row's length is checked before the out x in buffer is allocated, so the memory asked for is bounded by
    // what the file really holds (a header declaring a huge layer over short rows is refused, not allocated).
    for (int o = 0; o < L.out; ++o) {
      const nlohmann::json& row = jw[o];
      if (!row.is_array() || row.size() != static_cast<std::size_t>(L.in))
        throw InputError(io::field_error(source, wf + "[" + std::to_string(o) + "]",
                                         "expected " + std::to_string(L.in) + " values (in), got " +
                                             (row.is_array() ? std::to_string(row.size()) + " values"
                                                             : io::json_type_name(row))));
    }
    L.weight.resize(static_cast<std::size_t>(L.in) * L.out);
    for (int o = 0; o < L.out; ++o) {
      const std::string rf = wf + "[" + std::to_string(o) + "]";
      const nlohmann::json& row = jw[o];
      for (int i = 0; i < L.in; ++i) {
        const std::string ef = rf + "[" + std::to_string(i) + "]";
        const double v = lr.convert<double>(row[i], ef);
        const float f = static_cast<float>(v);
        if (!std::isfinite(f)) throw InputError(io::field_error(source, ef, "value does not fit a finite float"));
        L.weight[static_cast<std::size_t>(o) * L.in + i] = f;
      }
    }
    L.bias = read_floats(lr, "bias", L.out);
    lr.finish();
    prev = L.out;
    layers.push_back(std::move(L));
  }

  io::ObjectReader dr = r.object("decision");
  const auto gc = dr.get<double>("control_gain");
  const auto c = dr.get<double>("pinning_gain");
  const auto rho = dr.get<double>("rho_star");
  const auto threshold = dr.get_or<double>("threshold", 0.5);
  if (!(threshold > 0.0 && threshold < 1.0)) dr.fail("threshold", "expected a value in (0, 1)");
  dr.finish();
  pinning::RateParams params;
  try {
    params = pinning::RateParams(gc, c, rho);
  } catch (const std::invalid_argument& e) {
    throw InputError(io::field_error(source, "decision", e.what()));
  }

  const nlohmann::json& training = r.at("training");
  if (!training.is_object()) throw InputError(io::field_error(source, "training", "expected an object"));

  const nlohmann::json& jt = r.at("test_vectors");
  if (!jt.is_array() || jt.empty())
    throw InputError(io::field_error(source, "test_vectors",
                                     "expected a non-empty array of {\"input\", \"output\"} (the file's own check)"));
  std::vector<TestVector> tests;
  for (std::size_t t = 0; t < jt.size(); ++t) {
    io::ObjectReader tr(jt[t], source, "test_vectors[" + std::to_string(t) + "]");
    TestVector tv;
    tv.input = read_floats(tr, "input", d);
    tv.output = read_floats(tr, "output", n);
    tr.finish();
    tests.push_back(std::move(tv));
  }

  const auto sha = r.get<std::string>("sha256");
  r.finish();
  if (options.verify_hash) {
    const std::string actual = model_hash(doc);
    if (sha != actual && sha != legacy_model_hash(doc))
      r.fail("sha256", "hash mismatch: the file says " + sha + ", its content hashes to " + actual +
                           " (edited or corrupted; the hash covers the canonical dump without \"sha256\", see "
                           "docs/formats.md)");
  }

  std::optional<Model> model;
  try {
    model.emplace(n, std::move(mean), std::move(stdv), std::move(layers), params, static_cast<float>(threshold),
                  training, std::move(tests));
  } catch (const std::invalid_argument& e) {
    throw InputError(source + ": " + e.what());
  }
  model->set_source(source);
  if (options.run_test_vectors) {
    std::vector<float> scratch(model->scratch_size()), out(n);
    for (std::size_t t = 0; t < model->test_vectors().size(); ++t) {
      const TestVector& tv = model->test_vectors()[t];
      model->forward(tv.input.data(), out.data(), scratch.data());
      for (int i = 0; i < n; ++i) {
        const double err = std::abs(double(out[i]) - tv.output[i]);
        if (!(err <= kTestVectorTolerance * (1.0 + std::abs(double(tv.output[i])))))
          throw InputError(io::field_error(
              source, "test_vectors[" + std::to_string(t) + "].output[" + std::to_string(i) + "]",
              "the model computes " + str(out[i]) + ", the file says " + str(tv.output[i]) + " (tolerance " +
                  str(kTestVectorTolerance) + "): weights and test vectors disagree"));
      }
    }
  }
  return std::move(*model);
}

Model load_model(const std::filesystem::path& path, const LoadOptions& options) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw InputError(path.string() + ": no such model file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path.string() + ": cannot be opened for reading");
  std::ostringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  nlohmann::json doc;
  try {
    doc = io::parse_json_text(text, path.string());
  } catch (const InputError& e) {
    std::string msg = e.what();
    if (text.find("NaN") != std::string::npos || text.find("Infinity") != std::string::npos)
      msg += " (the file contains NaN or Infinity, which JSON cannot hold: every weight must be a finite number)";
    throw InputError(msg);
  }
  return parse_model(doc, path.string(), options);
}

// ---------------------------------------------------------------------------------------------------------------
// Writing

nlohmann::json model_to_json(const Model& m) {
  nlohmann::json doc = document_without_hash(m);
  doc["sha256"] = m.hash();
  return doc;
}

namespace {

nlohmann::json document_without_hash(const Model& m) {
  auto floats = [](const std::vector<float>& v) {
    nlohmann::json a = nlohmann::json::array();
    for (float x : v) a.push_back(short_float(x));
    return a;
  };
  nlohmann::json doc = nlohmann::json::object();
  doc["format"] = kModelFormat;
  doc["format_version"] = kModelFormatVersion;
  doc["n_agents"] = m.n_agents();
  doc["input"] = kModelInput;
  doc["input_size"] = m.input_size();
  doc["normalization"] = {{"mean", floats(m.mean())}, {"std", floats(m.std())}};
  nlohmann::json layers = nlohmann::json::array();
  for (const auto& L : m.layers()) {
    nlohmann::json w = nlohmann::json::array();
    for (int o = 0; o < L.out; ++o) {
      nlohmann::json row = nlohmann::json::array();
      for (int i = 0; i < L.in; ++i) row.push_back(short_float(L.weight[static_cast<std::size_t>(o) * L.in + i]));
      w.push_back(std::move(row));
    }
    layers.push_back({{"type", "dense"}, {"in", L.in}, {"out", L.out}, {"activation", to_string(L.activation)},
                      {"weight", std::move(w)}, {"bias", floats(L.bias)}});
  }
  doc["layers"] = std::move(layers);
  doc["decision"] = {{"control_gain", m.decision().control_gain},
                     {"pinning_gain", m.decision().pinning_gain},
                     {"rho_star", m.decision().rho_star}};
  if (m.threshold() != 0.5f) doc["decision"]["threshold"] = short_float(m.threshold());
  doc["training"] = m.training();
  nlohmann::json tests = nlohmann::json::array();
  for (const auto& tv : m.test_vectors()) tests.push_back({{"input", floats(tv.input)}, {"output", floats(tv.output)}});
  doc["test_vectors"] = std::move(tests);
  return doc;
}

}  // namespace

void save_model(const Model& model, const std::filesystem::path& path) {
  const nlohmann::json doc = model_to_json(model);
  std::string text = "{\n";
  bool first = true;
  for (auto it = doc.begin(); it != doc.end(); ++it) {
    if (!first) text += ",\n";
    first = false;
    text += nlohmann::json(it.key()).dump() + ": " + it.value().dump();
  }
  text += "\n}\n";
  std::filesystem::path tmp = path;
  tmp += ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw InputError(path.string() + ": cannot be opened for writing");
    out << text;
    out.close();
    if (!out) throw InputError(path.string() + ": write failed");
  }
  std::filesystem::rename(tmp, path);
}

}  // namespace pdma::infer
