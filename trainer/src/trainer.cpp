// The training loop. Determinism: every random draw comes from Rng(derive_seed(seed, {...})); a batch is split into
// fixed blocks of columns whose gradients are summed in block order, so a given seed gives the same bytes whatever
// the thread count. Config: config.cpp; split and targets: targets.cpp; checkpoints: checkpoint.cpp; the model
// file: export.cpp.
#include "pdma/trainer/trainer.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <stdexcept>

#include <omp.h>

#include <Eigen/Core>

#include "internal.hpp"
#include "pdma/core/error.hpp"
#include "pdma/pinning/random.hpp"

namespace pdma::trainer {

using namespace detail;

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

  TrainResult result;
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
        gather(data, targets, order.data() + start + lo, hi - lo, mean, inv_std, Xs[t], Ys[t],
               config.augment == Augment::none ? nullptr : &config, epoch);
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
  result.model = export_model(net, data, config, split, targets, mean, stdv, inv_std, result.history, result.best_epoch,
                              result.metrics);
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
