// What the trainer's sources share (not installed): timing, thread count, batched gathering and evaluation of a
// network on a split, the checkpoint file and the model export.
#pragma once

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "pdma/infer/model.hpp"
#include "pdma/trainer/network.hpp"
#include "pdma/trainer/trainer.hpp"

namespace pdma::trainer::detail {

using Clock = std::chrono::steady_clock;
/// Seconds since t0.
inline double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

/// `requested` threads, or OpenMP's default when it is 0.
int thread_count(int requested);

/// Loss and accuracies of a network on a set of samples.
struct Metrics {
  double loss = 0, exact = 0, bit = 0;
  std::size_t samples = 0;
};

/// Gathers standardised inputs and targets of samples idx[0..count) into the columns of X and Y; with `augment`
/// (training only), each sample is first relabelled by augmentation_permutation(*augment, N, epoch, sample).
void gather(const TrainingData& data, const std::vector<float>& targets, const std::uint32_t* idx, std::size_t count,
            const std::vector<float>& mean, const std::vector<float>& inv_std, Matrix<float>& X, Matrix<float>& Y,
            const TrainerConfig* augment = nullptr, int epoch = 0);

/// Loss (against `targets`), exact-set and per-bit accuracy (against the labels) over `indices`.
Metrics evaluate_split(const Mlp<float>& net, const TrainingData& data, const std::vector<float>& targets,
                       const std::vector<std::uint32_t>& indices, const std::vector<float>& mean,
                       const std::vector<float>& inv_std, float threshold, int threads);

/// {"samples", "loss", "exact_set_accuracy", "bit_accuracy"}.
nlohmann::json metrics_json(const Metrics& m);

/// Where a training run is: everything besides the parameters, the optimiser, the history and the sample order
/// that a checkpoint must hold to continue to the same bytes.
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

/// What a checkpoint must match to be resumed: the config (threads excluded) and the dataset.
std::string run_fingerprint(const TrainingData& data, const TrainerConfig& config);

/// Writes the checkpoint atomically (temporary file, fsync, rename).
void save_checkpoint(const std::filesystem::path& path, const std::string& fingerprint, const TrainState& st,
                     const Mlp<float>& net, const Adam<float>& adam, const Mlp<float>& best,
                     const std::vector<EpochLog>& history, const std::vector<std::uint32_t>& order);

/// Reads a checkpoint written by save_checkpoint for the same fingerprint; throws pdma::InputError otherwise.
void load_checkpoint(const std::filesystem::path& path, const std::string& fingerprint, TrainState& st,
                     Mlp<float>& net, Adam<float>& adam, Mlp<float>& best, std::vector<EpochLog>& history,
                     std::vector<std::uint32_t>& order);

/// The self-verifying model file of a trained network: its layers, the input standardisation, test vectors
/// (evenly spaced held-out samples with this trainer's own scores) and the record of the training run.
infer::Model export_model(const Mlp<float>& net, const TrainingData& data, const TrainerConfig& config,
                          const Split& split, const std::vector<float>& targets, const std::vector<float>& mean,
                          const std::vector<float>& stdv, const std::vector<float>& inv_std,
                          const std::vector<EpochLog>& history, int best_epoch, const nlohmann::json& metrics);

}  // namespace pdma::trainer::detail
