// The training loop. Determinism: every random draw comes from Rng(derive_seed(seed, {...}));
// a batch is split into `threads` contiguous column blocks whose gradients are summed in block order, so a given
// seed and thread count always gives the same bytes.
#include "pdma/trainer/trainer.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cmath>
#include <fstream>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <unordered_map>

#include <unistd.h>

#include <omp.h>

#include <Eigen/Core>

#include "pdma/core/error.hpp"
#include "pdma/core/json_reader.hpp"
#include "pdma/core/sha256.hpp"
#include "pdma/core/version.hpp"
#include "pdma/pinning/random.hpp"
#include "pdma/trainer/network.hpp"

namespace pdma::trainer {
namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

std::string_view to_string(Schedule s) {
  switch (s) {
    case Schedule::constant: return "constant";
    case Schedule::cosine: return "cosine";
    case Schedule::step: return "step";
  }
  return "?";
}
std::string_view to_string(StopMetric m) { return m == StopMetric::val_loss ? "val_loss" : "val_exact"; }
std::string_view to_string(TargetKind k) { return k == TargetKind::label ? "label" : "min_cardinality_sets"; }

/// Packs the adjacency of a vectorised Laplacian row into bytes: equal graphs give equal keys.
std::string adjacency_bits(const float* v, int n) {
  std::string key((static_cast<std::size_t>(n) * (n - 1) / 2 + 7) / 8, '\0');
  std::size_t bit = 0, idx = 0;
  for (int i = 0; i < n; ++i) {
    ++idx;  // diagonal
    for (int j = i + 1; j < n; ++j, ++idx, ++bit)
      if (v[idx] != 0.0f) key[bit / 8] = static_cast<char>(key[bit / 8] | (1 << (bit % 8)));
  }
  return key;
}

void laplacian_matrix(const float* v, int n, Eigen::MatrixXd& L) {
  L.resize(n, n);
  int idx = 0;
  for (int i = 0; i < n; ++i)
    for (int j = i; j < n; ++j, ++idx) L(i, j) = L(j, i) = v[idx];
}

int thread_count(int requested) { return requested > 0 ? requested : std::max(1, omp_get_max_threads()); }

}  // namespace

// ---------------------------------------------------------------------------------------------------------------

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

void TrainerConfig::validate() const {
  auto bad = [](const std::string& field, const std::string& what) {
    throw std::invalid_argument("trainer config: field '" + field + "': " + what);
  };
  if (hidden.empty()) bad("hidden", "expected at least one hidden layer");
  for (std::size_t i = 0; i < hidden.size(); ++i)
    if (hidden[i] < 1 || hidden[i] > 8192) bad("hidden[" + std::to_string(i) + "]", "expected 1..8192");
  if (epochs < 1) bad("epochs", "expected >= 1, got " + std::to_string(epochs));
  if (batch_size < 1) bad("batch_size", "expected >= 1, got " + std::to_string(batch_size));
  if (!(learning_rate > 0 && learning_rate < 10)) bad("learning_rate", "expected a value in (0, 10)");
  if (!(weight_decay >= 0 && weight_decay < 1)) bad("weight_decay", "expected a value in [0, 1)");
  if (!(min_lr_factor > 0 && min_lr_factor <= 1)) bad("schedule.min_factor", "expected a value in (0, 1]");
  if (step_every < 1) bad("schedule.every", "expected >= 1");
  if (!(step_gamma > 0 && step_gamma <= 1)) bad("schedule.gamma", "expected a value in (0, 1]");
  if (patience < 0) bad("early_stopping.patience", "expected >= 0");
  if (!(validation_fraction > 0 && validation_fraction < 1)) bad("split.validation", "expected a value in (0, 1)");
  if (!(test_fraction >= 0 && validation_fraction + test_fraction < 1))
    bad("split.test", "expected >= 0 with validation + test < 1");
  if (!(label_weight >= 0 && label_weight <= 1)) bad("target.label_weight", "expected a value in [0, 1]");
  if (threads < 0 || threads > 1024) bad("threads", "expected 0 (default) .. 1024");
  if (test_vectors < 1 || test_vectors > 1000) bad("test_vectors", "expected 1..1000");
  if (!(threshold > 0 && threshold < 1)) bad("threshold", "expected a value in (0, 1)");
}

nlohmann::json TrainerConfig::to_json() const {
  nlohmann::json sched = {{"kind", to_string(schedule)}};
  if (schedule == Schedule::cosine) sched["min_factor"] = min_lr_factor;
  if (schedule == Schedule::step) sched["every"] = step_every, sched["gamma"] = step_gamma;
  return {{"hidden", hidden},
          {"activation", infer::to_string(activation)},
          {"epochs", epochs},
          {"batch_size", batch_size},
          {"learning_rate", learning_rate},
          {"weight_decay", weight_decay},
          {"schedule", sched},
          {"early_stopping", {{"metric", to_string(stop_metric)}, {"patience", patience}}},
          {"split", {{"validation", validation_fraction}, {"test", test_fraction}}},
          {"target", {{"kind", to_string(target)}, {"label_weight", label_weight}}},
          {"seed", seed},
          {"threads", threads},
          {"max_samples", max_samples},
          {"test_vectors", test_vectors},
          {"threshold", threshold}};
}

TrainerConfig TrainerConfig::from_json(const nlohmann::json& j, std::string_view source_view) {
  const std::string source(source_view);
  io::ObjectReader r(j, source);
  TrainerConfig c;
  c.hidden = r.get_or("hidden", c.hidden);
  if (const auto* a = r.find("activation")) {
    const auto name = r.convert<std::string>(*a, "activation");
    try {
      c.activation = infer::parse_activation(name);
    } catch (const std::invalid_argument& e) {
      r.fail("activation", e.what());
    }
  }
  c.epochs = r.get_or("epochs", c.epochs);
  c.batch_size = r.get_or("batch_size", c.batch_size);
  c.learning_rate = r.get_or("learning_rate", c.learning_rate);
  c.weight_decay = r.get_or("weight_decay", c.weight_decay);
  if (r.has("schedule")) {
    auto s = r.object("schedule");
    const auto kind = s.get<std::string>("kind");
    if (kind == "constant") c.schedule = Schedule::constant;
    else if (kind == "cosine") c.schedule = Schedule::cosine;
    else if (kind == "step") c.schedule = Schedule::step;
    else s.fail("kind", "expected \"constant\", \"cosine\" or \"step\", got \"" + kind + "\"");
    if (c.schedule == Schedule::cosine) c.min_lr_factor = s.get_or("min_factor", c.min_lr_factor);
    if (c.schedule == Schedule::step) {
      c.step_every = s.get_or("every", c.step_every);
      c.step_gamma = s.get_or("gamma", c.step_gamma);
    }
    s.finish();
  }
  if (r.has("early_stopping")) {
    auto s = r.object("early_stopping");
    if (s.has("metric")) {
      const auto m = s.get<std::string>("metric");
      if (m == "val_loss") c.stop_metric = StopMetric::val_loss;
      else if (m == "val_exact") c.stop_metric = StopMetric::val_exact;
      else s.fail("metric", "expected \"val_loss\" or \"val_exact\", got \"" + m + "\"");
    }
    c.patience = s.get_or("patience", c.patience);
    s.finish();
  }
  if (r.has("split")) {
    auto s = r.object("split");
    c.validation_fraction = s.get_or("validation", c.validation_fraction);
    c.test_fraction = s.get_or("test", c.test_fraction);
    s.finish();
  }
  if (r.has("target")) {
    auto s = r.object("target");
    const auto kind = s.get<std::string>("kind");
    if (kind == "label") c.target = TargetKind::label;
    else if (kind == "min_cardinality_sets") c.target = TargetKind::min_cardinality_sets;
    else s.fail("kind", "expected \"label\" or \"min_cardinality_sets\", got \"" + kind + "\"");
    c.label_weight = s.get_or("label_weight", c.label_weight);
    s.finish();
  }
  c.seed = r.get_or<std::uint64_t>("seed", c.seed);
  c.threads = r.get_or("threads", c.threads);
  c.max_samples = r.get_or<std::size_t>("max_samples", c.max_samples);
  c.test_vectors = r.get_or("test_vectors", c.test_vectors);
  c.threshold = static_cast<float>(r.get_or<double>("threshold", c.threshold));
  r.finish();
  try {
    c.validate();
  } catch (const std::invalid_argument& e) {
    std::string msg = e.what();
    const std::string prefix = "trainer config: ";
    if (msg.rfind(prefix, 0) == 0) msg = msg.substr(prefix.size());
    throw InputError(source + ": " + msg);
  }
  return c;
}

TrainerConfig TrainerConfig::from_file(const std::filesystem::path& path) {
  return from_json(io::read_json_file(path), path.string());
}

// ---------------------------------------------------------------------------------------------------------------

Split split_by_graph(const TrainingData& data, double validation_fraction, double test_fraction, std::uint64_t seed) {
  const int n = data.n_agents, d = data.input_size();
  std::unordered_map<std::string, std::uint32_t> ids;
  std::vector<std::uint32_t> group(data.size());
  for (std::size_t s = 0; s < data.size(); ++s) {
    auto [it, inserted] = ids.try_emplace(adjacency_bits(data.laplacian.data() + s * d, n),
                                          static_cast<std::uint32_t>(ids.size()));
    group[s] = it->second;
  }
  const std::size_t g = ids.size();
  std::vector<std::uint32_t> perm(g);
  std::iota(perm.begin(), perm.end(), 0u);
  pinning::Rng rng(pinning::derive_seed(seed, {0x5b117ull}));
  for (std::size_t i = g; i > 1; --i) std::swap(perm[i - 1], perm[rng.uniform_int(i)]);
  // perm[rank] = group; the first test share of ranks is the test split, the next the validation split.
  std::vector<std::uint8_t> where(g);
  Split sp;
  const auto n_test = static_cast<std::size_t>(std::llround(test_fraction * g));
  auto n_val = static_cast<std::size_t>(std::llround(validation_fraction * g));
  if (n_val == 0 && g - n_test > 1) n_val = 1;
  for (std::size_t r = 0; r < g; ++r) where[perm[r]] = r < n_test ? 2 : (r < n_test + n_val ? 1 : 0);
  sp.graphs_test = n_test;
  sp.graphs_validation = n_val;
  sp.graphs_train = g - n_test - n_val;
  for (std::size_t s = 0; s < data.size(); ++s) {
    const auto idx = static_cast<std::uint32_t>(s);
    (where[group[s]] == 2 ? sp.test : where[group[s]] == 1 ? sp.validation : sp.train).push_back(idx);
  }
  return sp;
}

std::vector<float> make_targets(const TrainingData& data, TargetKind kind, double label_weight) {
  const int n = data.n_agents, d = data.input_size();
  const std::size_t S = data.size();
  std::vector<float> y(S * n);
  for (std::size_t i = 0; i < y.size(); ++i) y[i] = data.pinning[i] ? 1.0f : 0.0f;
  if (kind == TargetKind::label) return y;
  for (std::size_t s = 0; s < S; ++s) {
    long long c = 1;
    const int k = data.cardinality[s];
    for (int i = 1; i <= k; ++i) c = c * (n - k + i) / i;
    if (c > 200000)
      throw std::invalid_argument("target min_cardinality_sets: C(" + std::to_string(n) + ", " + std::to_string(k) +
                                  ") sets per sample is too many; use target \"label\" at this N");
  }
#pragma omp parallel
  {
    pinning::RateEvaluator ev(n, data.params);
    Eigen::MatrixXd L;
    std::vector<std::uint8_t> mask(n);
    std::vector<int> combo(n);
    std::vector<double> count(n);
#pragma omp for schedule(dynamic, 256)
    for (std::int64_t s = 0; s < static_cast<std::int64_t>(S); ++s) {
      const int k = data.cardinality[s];
      if (k < 1 || k > n) continue;
      laplacian_matrix(data.laplacian.data() + s * d, n, L);
      ev.set_laplacian(L);
      std::fill(count.begin(), count.end(), 0.0);
      double total = 0;
      for (int i = 0; i < k; ++i) combo[i] = i;
      while (true) {
        std::fill(mask.begin(), mask.end(), 0);
        for (int i = 0; i < k; ++i) mask[combo[i]] = 1;
        if (ev.feasible(mask.data())) {
          total += 1;
          for (int i = 0; i < k; ++i) count[combo[i]] += 1;
        }
        int i = k - 1;
        while (i >= 0 && combo[i] == n - k + i) --i;
        if (i < 0) break;
        ++combo[i];
        for (int j = i + 1; j < k; ++j) combo[j] = combo[j - 1] + 1;
      }
      if (total == 0) continue;  // label not of minimum cardinality under these gains: keep the hard label
      for (int i = 0; i < n; ++i) {
        float& t = y[s * n + i];
        t = static_cast<float>(label_weight * t + (1.0 - label_weight) * count[i] / total);
      }
    }
  }
  return y;
}

// ---------------------------------------------------------------------------------------------------------------

namespace {

struct Metrics {
  double loss = 0, exact = 0, bit = 0;
  std::size_t samples = 0;
};

/// Gathers standardised inputs and targets of samples idx[0..count) into the columns of X and Y.
void gather(const TrainingData& data, const std::vector<float>& targets, const std::uint32_t* idx, std::size_t count,
            const std::vector<float>& mean, const std::vector<float>& inv_std, Matrix<float>& X, Matrix<float>& Y) {
  const int d = data.input_size(), n = data.n_agents;
  X.resize(d, static_cast<Eigen::Index>(count));
  Y.resize(n, static_cast<Eigen::Index>(count));
  for (std::size_t j = 0; j < count; ++j) {
    const float* v = data.laplacian.data() + static_cast<std::size_t>(idx[j]) * d;
    float* x = X.data() + j * d;
    for (int i = 0; i < d; ++i) x[i] = (v[i] - mean[i]) * inv_std[i];
    std::copy_n(targets.data() + static_cast<std::size_t>(idx[j]) * n, n, Y.data() + j * n);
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

}  // namespace

namespace {

// ---------------------------------------------------------------------------------------------------------------
// Checkpoints: "PDMACKPT", format version, fingerprint, then the state in a fixed order (native endianness: a
// checkpoint is for resuming on the machine that wrote it, not an exchange format).

constexpr char kCheckpointMagic[8] = {'P', 'D', 'M', 'A', 'C', 'K', 'P', 'T'};
constexpr std::uint32_t kCheckpointVersion = 1;

struct TrainState {
  int epoch = 1;                  // the epoch to run (or to continue)
  std::uint64_t start = 0;        // first sample position of `order` still to train in `epoch` (0 = shuffle first)
  double epoch_loss = 0;
  std::uint64_t batches = 0;
  bool finished = false;          // the loop ended (last epoch or early stop): only the final steps remain
  double best_score = std::numeric_limits<double>::infinity();
  int since_best = 0;
  int best_epoch = 0;
  double train_seconds = 0;
  std::uint64_t trained_samples = 0;
};

class Writer {
 public:
  explicit Writer(std::ostream& o) : o_(o) {}
  template <class T>
  void pod(const T& v) { o_.write(reinterpret_cast<const char*>(&v), sizeof v); }
  template <class T>
  void array(const T* p, std::size_t n) {
    pod(static_cast<std::uint64_t>(n));
    o_.write(reinterpret_cast<const char*>(p), static_cast<std::streamsize>(n * sizeof(T)));
  }
  void str(const std::string& s) { array(s.data(), s.size()); }
 private:
  std::ostream& o_;
};

class Reader {
 public:
  Reader(std::istream& i, std::string source) : i_(i), source_(std::move(source)) {}
  template <class T>
  T pod() {
    T v{};
    i_.read(reinterpret_cast<char*>(&v), sizeof v);
    if (!i_) fail("truncated");
    return v;
  }
  template <class T>
  void array(T* p, std::size_t expected) {
    const auto n = pod<std::uint64_t>();
    if (n != expected) fail("an array has " + std::to_string(n) + " values, expected " + std::to_string(expected));
    i_.read(reinterpret_cast<char*>(p), static_cast<std::streamsize>(n * sizeof(T)));
    if (!i_) fail("truncated");
  }
  std::string str() {
    const auto n = pod<std::uint64_t>();
    if (n > (1u << 20)) fail("a string of " + std::to_string(n) + " bytes");
    std::string s(n, '\0');
    i_.read(s.data(), static_cast<std::streamsize>(n));
    if (!i_) fail("truncated");
    return s;
  }
  [[noreturn]] void fail(const std::string& what) const {
    throw InputError(source_ + ": checkpoint: " + what + " (delete it or run without --resume to start over)");
  }
 private:
  std::istream& i_;
  std::string source_;
};

/// What a checkpoint must match to be resumed: the config (threads excluded: they change the bytes only through
/// the block summation, which does not depend on them) and the dataset.
std::string run_fingerprint(const TrainingData& data, const TrainerConfig& config) {
  nlohmann::json c = config.to_json();
  c.erase("threads");
  const nlohmann::json f = {{"config", c}, {"dataset", data.hash}, {"samples", data.size()}, {"n", data.n_agents}};
  return sha256_hex(f.dump());
}

template <class M>
void write_matrices(Writer& w, const std::vector<M>& ms) {
  w.pod(static_cast<std::uint64_t>(ms.size()));
  for (const auto& m : ms) w.array(m.data(), static_cast<std::size_t>(m.size()));
}
template <class M>
void read_matrices(Reader& r, std::vector<M>& ms) {
  if (r.pod<std::uint64_t>() != ms.size()) r.fail("the layer count differs");
  for (auto& m : ms) r.array(m.data(), static_cast<std::size_t>(m.size()));
}

void save_checkpoint(const std::filesystem::path& path, const std::string& fingerprint, const TrainState& st,
                     const Mlp<float>& net, const Adam<float>& adam, const Mlp<float>& best,
                     const std::vector<EpochLog>& history, const std::vector<std::uint32_t>& order) {
  const std::filesystem::path tmp = path.string() + ".tmp";
  {
    std::ofstream o(tmp, std::ios::binary | std::ios::trunc);
    if (!o) throw std::runtime_error(tmp.string() + ": cannot write the checkpoint");
    Writer w(o);
    o.write(kCheckpointMagic, sizeof kCheckpointMagic);
    w.pod(kCheckpointVersion);
    w.str(fingerprint);
    w.pod(st);
    write_matrices(w, net.W);
    write_matrices(w, net.b);
    write_matrices(w, adam.mW);
    write_matrices(w, adam.vW);
    write_matrices(w, adam.mb);
    write_matrices(w, adam.vb);
    w.pod(adam.step);
    write_matrices(w, best.W);
    write_matrices(w, best.b);
    w.array(history.data(), history.size());
    w.array(order.data(), order.size());
    o.flush();
    if (!o) throw std::runtime_error(tmp.string() + ": write failed");
  }
  {
    // fsync the data before the rename so a crash leaves either the old or the new checkpoint.
    std::FILE* f = std::fopen(tmp.c_str(), "rb+");
    if (f) {
      ::fsync(::fileno(f));
      std::fclose(f);
    }
  }
  std::filesystem::rename(tmp, path);
}

void load_checkpoint(const std::filesystem::path& path, const std::string& fingerprint, TrainState& st,
                     Mlp<float>& net, Adam<float>& adam, Mlp<float>& best, std::vector<EpochLog>& history,
                     std::vector<std::uint32_t>& order) {
  std::ifstream i(path, std::ios::binary);
  if (!i) throw InputError(path.string() + ": no checkpoint to resume from (run without --resume)");
  Reader r(i, path.string());
  char magic[sizeof kCheckpointMagic];
  i.read(magic, sizeof magic);
  if (!i || !std::equal(magic, magic + sizeof magic, kCheckpointMagic)) r.fail("not a pdma trainer checkpoint");
  const auto version = r.pod<std::uint32_t>();
  if (version != kCheckpointVersion) r.fail("format version " + std::to_string(version) + ", expected 1");
  if (r.str() != fingerprint) r.fail("written for another config or dataset");
  st = r.pod<TrainState>();
  read_matrices(r, net.W);
  read_matrices(r, net.b);
  read_matrices(r, adam.mW);
  read_matrices(r, adam.vW);
  read_matrices(r, adam.mb);
  read_matrices(r, adam.vb);
  adam.step = r.pod<long long>();
  best = net;
  read_matrices(r, best.W);
  read_matrices(r, best.b);
  const auto h = r.pod<std::uint64_t>();
  if (h > 1000000) r.fail("history of " + std::to_string(h) + " epochs");
  history.resize(h);
  i.read(reinterpret_cast<char*>(history.data()), static_cast<std::streamsize>(h * sizeof(EpochLog)));
  if (!i) r.fail("truncated");
  r.array(order.data(), order.size());
  if (i.peek() != std::char_traits<char>::eof()) r.fail("trailing bytes");
  if (st.epoch < 1 || st.start > order.size()) r.fail("inconsistent position");
}

}  // namespace

TrainResult train(const TrainingData& data_in, const TrainerConfig& config, const ProgressFn& progress) {
  return train(data_in, config, progress, TrainControl{});
}

TrainResult train(const TrainingData& data_in, const TrainerConfig& config, const ProgressFn& progress,
                  const TrainControl& control) {
  config.validate();
  data_in.check();
  const TrainingData* data_ptr = &data_in;
  TrainingData truncated;
  if (config.max_samples > 0 && config.max_samples < data_in.size()) {
    truncated = data_in;
    truncated.truncate(config.max_samples);
    data_ptr = &truncated;
  }
  const TrainingData& data = *data_ptr;
  if (data.size() < 3) throw std::invalid_argument("training data: need at least 3 samples, got " +
                                                   std::to_string(data.size()));
  const int threads = thread_count(config.threads);
  omp_set_num_threads(threads);
  Eigen::setNbThreads(1);  // parallelism is ours (batch blocks), not Eigen's
  const int n = data.n_agents, d = data.input_size();
  const auto t_start = Clock::now();

  TrainResult result{infer::Model(1, {0.0f}, {1.0f}, {infer::DenseLayer{1, 1, infer::Activation::sigmoid, {0.0f}, {0.0f}}},
                                  pinning::RateParams{}),
                     {}, {}, 0, {}, 0.0, 0.0};
  result.split = split_by_graph(data, config.validation_fraction, config.test_fraction, config.seed);
  const Split& split = result.split;
  if (split.train.empty() || split.validation.empty())
    throw std::invalid_argument("training data: " + std::to_string(split.graphs_train + split.graphs_validation +
                                                                    split.graphs_test) +
                                " unique graphs are too few for a train/validation split");
  const std::vector<float> targets = make_targets(data, config.target, config.label_weight);

  // Input standardisation from the training split; a constant feature gets std 1.
  std::vector<float> mean(d), stdv(d), inv_std(d);
  {
    std::vector<double> s1(d, 0.0), s2(d, 0.0);
    for (std::uint32_t idx : split.train) {
      const float* v = data.laplacian.data() + static_cast<std::size_t>(idx) * d;
      for (int i = 0; i < d; ++i) s1[i] += v[i], s2[i] += double(v[i]) * v[i];
    }
    const double m = static_cast<double>(split.train.size());
    for (int i = 0; i < d; ++i) {
      const double mu = s1[i] / m, var = std::max(0.0, s2[i] / m - mu * mu);
      mean[i] = static_cast<float>(mu);
      stdv[i] = var > 1e-12 ? static_cast<float>(std::sqrt(var)) : 1.0f;
      inv_std[i] = 1.0f / stdv[i];
    }
  }

  Mlp<float> net(d, config.hidden, n, config.activation, config.seed);
  Adam<float> adam(net);
  Mlp<float> best = net;
  // Each batch is cut into fixed blocks of kBlock columns whose gradients are summed in block order: the result
  // does not depend on the thread count.
  constexpr std::size_t kBlock = 64;
  const std::size_t B = static_cast<std::size_t>(config.batch_size);
  const std::size_t max_blocks = (B + kBlock - 1) / kBlock;
  std::vector<Workspace<float>> ws(max_blocks);
  std::vector<Matrix<float>> Xs(max_blocks), Ys(max_blocks);
  std::vector<double> loss_part(max_blocks);
  std::vector<std::uint32_t> order = split.train;
  TrainState st;
  const std::string fingerprint = control.checkpoint.empty() ? std::string() : run_fingerprint(data, config);
  if (control.resume) {
    if (control.checkpoint.empty()) throw std::invalid_argument("TrainControl.resume needs a checkpoint path");
    load_checkpoint(control.checkpoint, fingerprint, st, net, adam, best, result.history, order);
    result.best_epoch = st.best_epoch;
    result.resumed = true;
  }
  auto checkpoint = [&] {
    if (control.checkpoint.empty()) return;
    st.best_epoch = result.best_epoch;
    save_checkpoint(control.checkpoint, fingerprint, st, net, adam, best, result.history, order);
  };
  long long batches_this_run = 0;
  auto stop_requested = [&] {
    return (control.stop && control.stop->load()) || (control.stop_after && control.stop_after(batches_this_run));
  };

  for (int epoch = st.epoch; !st.finished && epoch <= config.epochs; ++epoch) {
    const auto t0 = Clock::now();
    double lr = config.learning_rate;
    if (config.schedule == Schedule::cosine) {
      const double t = config.epochs > 1 ? double(epoch - 1) / (config.epochs - 1) : 1.0;
      lr *= config.min_lr_factor + (1 - config.min_lr_factor) * 0.5 * (1 + std::cos(3.14159265358979323846 * t));
    } else if (config.schedule == Schedule::step) {
      lr *= std::pow(config.step_gamma, (epoch - 1) / config.step_every);
    }
    if (st.start == 0) {
      pinning::Rng rng(pinning::derive_seed(config.seed, {0xe90c4ull, static_cast<std::uint64_t>(epoch)}));
      for (std::size_t i = order.size(); i > 1; --i) std::swap(order[i - 1], order[rng.uniform_int(i)]);
      st.epoch_loss = 0;
      st.batches = 0;
    }
    const std::size_t first = st.start;
    for (std::size_t start = first; start < order.size(); start += B) {
      const std::size_t b = std::min(B, order.size() - start);
      const float scale = 1.0f / static_cast<float>(b * n);
      const int blocks = static_cast<int>((b + kBlock - 1) / kBlock);
#pragma omp parallel for schedule(static, 1) num_threads(std::min(threads, blocks))
      for (int t = 0; t < blocks; ++t) {
        const std::size_t lo = t * kBlock, hi = std::min(b, lo + kBlock);
        gather(data, targets, order.data() + start + lo, hi - lo, mean, inv_std, Xs[t], Ys[t]);
        forward(net, Xs[t], ws[t]);
        loss_part[t] = bce_with_logits<float>(ws[t].Z.back(), Ys[t], scale, ws[t].dZ);
        backward(net, Xs[t], ws[t]);
      }
      for (int t = 1; t < blocks; ++t)
        for (std::size_t l = 0; l < net.layers(); ++l) {
          ws[0].dW[l] += ws[t].dW[l];
          ws[0].db[l] += ws[t].db[l];
        }
      double batch_loss = 0;
      for (int t = 0; t < blocks; ++t) batch_loss += loss_part[t];
      st.epoch_loss += batch_loss;
      ++st.batches;
      adam.update(net, ws[0].dW, ws[0].db, static_cast<float>(lr), static_cast<float>(config.weight_decay));
      ++batches_this_run;
      if (start + b < order.size() && stop_requested()) {
        st.start = start + b;
        st.train_seconds += since(t0);
        st.trained_samples += start + b - first;
        st.epoch = epoch;
        checkpoint();
        result.interrupted = true;
        return result;
      }
    }
    const double train_s = since(t0);
    st.train_seconds += train_s;
    st.trained_samples += order.size() - first;
    st.start = 0;
    const Metrics val = evaluate_split(net, data, targets, split.validation, mean, inv_std, config.threshold, threads);
    EpochLog log;
    log.epoch = epoch;
    log.learning_rate = lr;
    log.train_loss = st.epoch_loss / std::max<std::uint64_t>(1, st.batches);
    log.val_loss = val.loss;
    log.val_exact = val.exact;
    log.val_bit = val.bit;
    log.seconds = since(t0);
    log.samples_per_s = (order.size() - first) / std::max(train_s, 1e-9);
    result.history.push_back(log);
    if (progress) progress(log);
    const double score = config.stop_metric == StopMetric::val_loss ? val.loss : -val.exact;
    if (score < st.best_score) {
      st.best_score = score;
      best = net;
      result.best_epoch = epoch;
      st.since_best = 0;
    } else if (config.patience > 0 && ++st.since_best >= config.patience) {
      st.finished = true;
    }
    if (epoch == config.epochs) st.finished = true;
    st.epoch = epoch + 1;
    checkpoint();
    if (!st.finished && stop_requested()) {
      result.interrupted = true;
      return result;
    }
  }
  const double train_seconds = st.train_seconds;
  const std::uint64_t trained_samples = st.trained_samples;
  net = best;

  const Metrics val = evaluate_split(net, data, targets, split.validation, mean, inv_std, config.threshold, threads);
  const Metrics test = evaluate_split(net, data, targets, split.test, mean, inv_std, config.threshold, threads);
  result.metrics = {{"validation", metrics_json(val)}, {"test", metrics_json(test)}};
  result.train_seconds = since(t_start);
  result.train_samples_per_s = trained_samples / std::max(train_seconds, 1e-9);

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
      {"epochs_run", result.history.size()},
      {"best_epoch", result.best_epoch},
      {"metrics", result.metrics},
      {"pdma_version", kVersion}};
  result.model = infer::Model(n, mean, stdv, std::move(layers), data.params, config.threshold, std::move(training),
                              std::move(tvs));
  return result;
}

void write_history_csv(const std::vector<EpochLog>& history, const std::filesystem::path& path) {
  std::ofstream out(path, std::ios::trunc);
  if (!out) throw InputError(path.string() + ": cannot be opened for writing");
  out << "epoch,learning_rate,train_loss,val_loss,val_exact,val_bit,seconds,samples_per_s\n";
  out.precision(8);
  for (const auto& h : history)
    out << h.epoch << ',' << h.learning_rate << ',' << h.train_loss << ',' << h.val_loss << ',' << h.val_exact << ','
        << h.val_bit << ',' << h.seconds << ',' << h.samples_per_s << '\n';
  if (!out) throw InputError(path.string() + ": write failed");
}

std::filesystem::path history_path(const std::filesystem::path& model_path) {
  std::filesystem::path p = model_path;
  p.replace_extension(".history.csv");
  return p;
}

}  // namespace pdma::trainer
