// Training throughput (samples/s) of the 55-128-128-10 MLP, batch 256, Adam, on 1 and 2 threads: one epoch of the
// real trainer over 65,536 samples of random N = 10 graphs (the time of forward, backward and update only, as the
// trainer reports it). Compare with bench/trainer/torch_train.py run right after, same shapes and threads:
//   bench/trainer/compare_torch.sh build-infer
#include <benchmark/benchmark.h>

#include "pdma/pinning/topology.hpp"
#include "pdma/trainer/trainer.hpp"

namespace {

const pdma::trainer::TrainingData& data() {
  static const pdma::trainer::TrainingData d = [] {
    pdma::trainer::TrainingData t;
    t.n_agents = 10;
    t.name = "bench";
    pdma::pinning::Rng rng(1);
    std::vector<float> v(55);
    for (int s = 0; s < 65536 * 10 / 8; ++s) {
      const auto g = pdma::pinning::erdos_renyi(10, 0.2 + 0.4 * rng.uniform01(), rng);
      pdma::pinning::vectorize_laplacian(g, v.data());
      t.laplacian.insert(t.laplacian.end(), v.begin(), v.end());
      int k = 0;
      for (int i = 0; i < 10; ++i) {
        const bool pin = rng.bernoulli(0.3);
        t.pinning.push_back(pin);
        k += pin;
      }
      t.cardinality.push_back(static_cast<std::uint8_t>(k));
      t.rate.push_back(1.0);
    }
    return t;
  }();
  return d;
}

void BM_TrainEpoch(benchmark::State& state) {
  pdma::trainer::TrainerConfig c;
  c.hidden = {128, 128};
  c.batch_size = 256;
  c.epochs = 1;
  c.patience = 0;
  c.threads = static_cast<int>(state.range(0));
  c.validation_fraction = 0.1;
  c.test_fraction = 0.0;
  double sps = 0;
  for (auto _ : state) {
    const auto r = pdma::trainer::train(data(), c);
    sps = r.train_samples_per_s;
    state.SetIterationTime(r.history.back().seconds);
  }
  state.counters["samples_per_s"] = sps;
}
BENCHMARK(BM_TrainEpoch)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->Iterations(3);

}  // namespace

BENCHMARK_MAIN();
