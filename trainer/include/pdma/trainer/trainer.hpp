// Training the pinning MLP: data in memory, strict config, split by unique graph, mini-batch
// Adam(W) on the BCE over the N pin bits, LR schedule, early stopping, and the self-verifying model file.
#pragma once

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "pdma/infer/model.hpp"
#include "pdma/pinning/rate.hpp"

namespace pdma::trainer {

/// Labelled samples in memory (the columns of a dataset file the trainer and evaluation use).
struct TrainingData {
  int n_agents = 0;
  std::vector<float> laplacian;          ///< S x N(N+1)/2, row-major (pinning::vectorize_laplacian)
  std::vector<std::uint8_t> pinning;     ///< S x N, 1 = pinned in the label
  std::vector<double> rate;              ///< S: Gc * lambda_min of the label (1/s)
  std::vector<std::uint8_t> cardinality; ///< S
  std::vector<std::uint8_t> optimal;     ///< S: 1 when the label is proven optimal
  pinning::RateParams params;            ///< gains and rho* of the labels
  std::string name;                      ///< dataset name (file stem)
  std::string hash;                      ///< dataset content hash (SHA-256 hex, pdma::dataset::content_hash)
  std::uint64_t seed = 0;                ///< the dataset's generator seed
  std::string labeler;                   ///< "exact" | "ga"

  std::size_t size() const noexcept { return rate.size(); }
  int input_size() const noexcept { return n_agents * (n_agents + 1) / 2; }
  /// Throws std::invalid_argument when column lengths disagree with size() and N.
  void check() const;
  /// Keeps the first `count` samples (no-op when count >= size()).
  void truncate(std::size_t count);
};

/// Reads a dataset file (pdma::dataset, format v1) into memory; at most `max_samples` (0 = all) first rows.
/// Throws pdma::InputError for an unreadable, foreign or incomplete file.
TrainingData load_dataset(const std::filesystem::path& path, std::size_t max_samples = 0);

enum class Schedule { constant, cosine, step };
enum class StopMetric { val_loss, val_exact };
/// What the N output bits are trained towards.
enum class TargetKind {
  label,                 ///< the dataset's (optimal) set, 0/1
  min_cardinality_sets,  ///< label_weight * label + (1 - label_weight) * the share of all minimum-cardinality
                         ///< feasible sets that contain each agent (soft targets)
};

/// Relabelling of the agents applied to training samples (a symmetry of (33)-(34): for a permutation pi, the graph
/// with agent i renamed pi[i] has the optimal sets of the original with the same renaming, at the same lambda_min).
enum class Augment {
  none,
  random,    ///< a uniformly random permutation of the N agents
  dihedral,  ///< a rotation i -> i + s (mod N), optionally followed by the reflection i -> -i (mod N): the
             ///< symmetries of the ring lattice of a Watts-Strogatz graph
};

/// Trainer settings; the JSON form is documented in docs/formats.md ("Trainer configuration").
struct TrainerConfig {
  std::vector<int> hidden{128, 128};
  infer::Activation activation = infer::Activation::relu;
  int epochs = 60;
  int batch_size = 256;
  double learning_rate = 2e-3;
  double weight_decay = 1e-5;          ///< decoupled (AdamW), per step, times the learning rate
  Schedule schedule = Schedule::cosine;
  double min_lr_factor = 0.02;         ///< cosine: final LR = learning_rate * min_lr_factor
  int step_every = 20;                 ///< step: multiply by step_gamma every step_every epochs
  double step_gamma = 0.5;
  StopMetric stop_metric = StopMetric::val_exact;
  int patience = 12;                   ///< epochs without improvement before stopping (0 = never stop early)
  double validation_fraction = 0.1;    ///< of the unique graphs
  double test_fraction = 0.1;          ///< of the unique graphs (held out, evaluated at the end)
  TargetKind target = TargetKind::label;
  double label_weight = 0.5;           ///< min_cardinality_sets only
  Augment augment = Augment::none;     ///< relabelling of training samples (validation and test are never relabelled)
  double augment_probability = 1.0;    ///< share of training samples relabelled each epoch (drawn per sample)
  std::uint64_t seed = 1;
  int threads = 0;                     ///< 0 = OpenMP's default
  std::size_t max_samples = 0;         ///< 0 = all
  int test_vectors = 8;                ///< written into the model file
  float threshold = 0.5f;

  /// Throws std::invalid_argument naming the field and the value when a setting is out of range.
  void validate() const;
  /// The config as JSON (every key, defaults included).
  nlohmann::json to_json() const;
  /// Strict reader (unknown keys refused); throws pdma::InputError "<source>: field '<path>': ...".
  static TrainerConfig from_json(const nlohmann::json& j, std::string_view source);
  static TrainerConfig from_file(const std::filesystem::path& path);
};

/// One line of the training history.
struct EpochLog {
  int epoch = 0;             ///< 1-based
  double learning_rate = 0;
  double train_loss = 0;     ///< mean BCE over the epoch's batches
  double val_loss = 0;
  double val_exact = 0;      ///< share of validation samples whose thresholded set equals the label
  double val_bit = 0;        ///< share of validation bits equal to the label's
  double seconds = 0;        ///< wall time of the epoch (training + validation)
  double samples_per_s = 0;  ///< training samples per second in this epoch
};

/// Which samples went where (by unique graph; drawn from the seed).
struct Split {
  std::vector<std::uint32_t> train, validation, test;  ///< sample indices
  std::size_t graphs_train = 0, graphs_validation = 0, graphs_test = 0;
};

/// Splits the unique graphs of `data` (equal adjacency = same graph) into train/validation/test by a shuffle
/// drawn from `seed`; no graph lands in two splits.
Split split_by_graph(const TrainingData& data, double validation_fraction, double test_fraction, std::uint64_t seed);

/// Per-bit targets for `data` (S x N, row-major) under `kind`. min_cardinality_sets enumerates every set of the
/// label's cardinality with the Cholesky test (OpenMP over samples).
std::vector<float> make_targets(const TrainingData& data, TargetKind kind, double label_weight);

/// The relabelling of training sample `sample` in epoch `epoch` (1-based) under `config`: pi[i] is the new index of
/// agent i, or an empty vector when the sample is left as it is. Drawn from (seed, epoch, sample) only, so it does
/// not depend on the thread count or the batch order.
std::vector<int> augmentation_permutation(const TrainerConfig& config, int n_agents, int epoch, std::uint32_t sample);

/// Relabels one sample: `laplacian` is a vectorised Laplacian (pinning::vectorize_laplacian, N(N+1)/2 values),
/// `per_agent` N values (a label or targets); the outputs describe the graph with agent i renamed pi[i].
void permute_sample(const std::vector<int>& pi, const float* laplacian, const float* per_agent, float* laplacian_out,
                    float* per_agent_out);

struct TrainResult {
  std::optional<infer::Model> model;  ///< the trained model; empty when the run was interrupted
  std::vector<EpochLog> history;
  Split split;
  int best_epoch = 0;
  nlohmann::json metrics;      ///< final validation and test metrics (also in model.training())
  double train_seconds = 0;         ///< wall time of train()
  double train_samples_per_s = 0;   ///< training samples per second over all epochs (forward + backward + update)
  /// Stopped by TrainControl before the end: `model` is empty, the checkpoint holds the state to resume from.
  bool interrupted = false;
  bool resumed = false;             ///< started from a checkpoint
};

/// Checkpointing and interruption of train() (all optional).
struct TrainControl {
  /// Written atomically (temp file, fsync, rename) after every epoch and when stopped ("" = no checkpoint).
  /// Binary; holds the parameters, the Adam moments, the best model so far, the history, the sample order and the
  /// position inside the epoch, plus a fingerprint of the config (threads excluded) and the dataset.
  std::filesystem::path checkpoint;
  /// Continue from `checkpoint`; the result is byte-identical to an uninterrupted run with the same thread count.
  /// A checkpoint of another config or dataset is refused (pdma::InputError).
  bool resume = false;
  /// Checked after every mini-batch: when set, the state is checkpointed and train() returns with interrupted.
  const std::atomic<bool>* stop = nullptr;
  /// The same, as a callback (tests); called after every mini-batch with the number of batches run so far.
  std::function<bool(long long)> stop_after;
};

/// Called after every epoch (e.g. to print progress); silent by default.
using ProgressFn = std::function<void(const EpochLog&)>;

/// Trains on `data` with `config`; deterministic for a given seed and thread count.
TrainResult train(const TrainingData& data, const TrainerConfig& config, const ProgressFn& progress = {});
/// The same with checkpoints, resume and a stop flag (see TrainControl).
TrainResult train(const TrainingData& data, const TrainerConfig& config, const ProgressFn& progress,
                  const TrainControl& control);

/// Writes the history as CSV (header: epoch,learning_rate,train_loss,val_loss,val_exact,val_bit,seconds,samples_per_s).
void write_history_csv(const std::vector<EpochLog>& history, const std::filesystem::path& path);
/// The history file next to a model: models/NAME.json -> models/NAME.history.csv.
std::filesystem::path history_path(const std::filesystem::path& model_path);

}  // namespace pdma::trainer
