// The trainer end to end on in-memory data: learns a synthetic task, is deterministic, splits by graph, builds
// soft targets that match a brute-force count, refuses bad configs, writes loadable self-verifying models, and
// measures label margins that match a brute force.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <set>
#include <string>

#include "pdma/core/error.hpp"
#include "pdma/core/json_reader.hpp"
#include "pdma/infer/decide.hpp"
#include "pdma/pinning/rate.hpp"
#include "pdma/pinning/solver.hpp"
#include "pdma/pinning/topology.hpp"
#include "pdma/trainer/evaluate.hpp"
#include "pdma/trainer/trainer.hpp"
#include "exact_data.hpp"

namespace fs = std::filesystem;
using namespace pdma;
using namespace pdma::trainer;
using pdma::trainer::test::append_exact;
using pdma::trainer::test::exact_labelled;

namespace {

/// Random ER graphs on n agents; label bit i = 1 when agent i has degree <= 1 (a synthetic, learnable task).
TrainingData synthetic(int n, std::size_t count, std::uint64_t seed) {
  TrainingData d;
  d.n_agents = n;
  d.name = "synthetic";
  pinning::Rng rng(seed);
  std::vector<float> v(d.input_size());
  for (std::size_t s = 0; s < count; ++s) {
    const auto g = pinning::erdos_renyi(n, 0.15 + 0.3 * rng.uniform01(), rng);
    pinning::vectorize_laplacian(g, v.data());
    d.laplacian.insert(d.laplacian.end(), v.begin(), v.end());
    int k = 0;
    for (int i = 0; i < n; ++i) {
      const bool pin = g.degree(i) <= 1;
      d.pinning.push_back(pin);
      k += pin;
    }
    d.cardinality.push_back(static_cast<std::uint8_t>(k));
    d.rate.push_back(1.0);
    d.optimal.push_back(1);
  }
  return d;
}

TrainerConfig small_config() {
  TrainerConfig c;
  c.hidden = {32, 32};
  c.epochs = 40;
  c.batch_size = 64;
  c.learning_rate = 3e-3;
  c.patience = 0;
  c.seed = 5;
  c.threads = 2;
  return c;
}

// A model after one epoch of small_config() on `data`.
infer::Model one_epoch_model(const TrainingData& data) {
  TrainerConfig c = small_config();
  c.epochs = 1;
  return train(data, c).model.value();
}
// Evaluation without label margins, timing `latency` decisions and `solver` exact solves.
EvaluateOptions quick_evaluation(std::size_t latency, std::size_t solver) {
  EvaluateOptions eo;
  eo.latency_samples = latency;
  eo.solver_samples = solver;
  eo.label_margins = false;
  return eo;
}

}  // namespace

TEST(Trainer, LearnsASyntheticTask) {
  // Stated accuracy: >= 95% exact-set accuracy on held-out graphs for "pin the agents of degree <= 1", N = 6.
  const TrainingData data = synthetic(6, 6000, 1);
  const TrainResult r = train(data, small_config());
  const double test_exact = r.metrics["test"]["exact_set_accuracy"].get<double>();
  EXPECT_GE(test_exact, 0.95) << r.metrics.dump();
  EXPECT_GE(r.metrics["test"]["bit_accuracy"].get<double>(), 0.99);
  EXPECT_LT(r.history.back().train_loss, r.history.front().train_loss);
  EXPECT_EQ(r.model->n_agents(), 6);
  EXPECT_LT(r.model->test_vector_error(), 1e-5);
}

TEST(Trainer, SameSeedGivesTheSameModelBytesForAnyThreadCount) {
  const TrainingData data = synthetic(5, 1500, 2);
  TrainerConfig c = small_config();
  c.epochs = 4;
  // Same bytes for the same seed whatever the thread count (gradients are summed over fixed blocks).
  const std::string a = infer::model_to_json(train(data, c).model.value()).dump();
  EXPECT_EQ(a, infer::model_to_json(train(data, c).model.value()).dump());
  c.threads = 1;
  EXPECT_EQ(a, infer::model_to_json(train(data, c).model.value()).dump());
  c.seed = 6;
  EXPECT_NE(a, infer::model_to_json(train(data, c).model.value()).dump());
}

TEST(Trainer, SplitsByUniqueGraph) {
  TrainingData data = synthetic(4, 3000, 3);  // N = 4: few distinct graphs, many repeats
  const Split sp = split_by_graph(data, 0.2, 0.2, 11);
  EXPECT_EQ(sp.train.size() + sp.validation.size() + sp.test.size(), data.size());
  auto keys = [&](const std::vector<std::uint32_t>& idx) {
    std::set<std::vector<float>> k;
    for (auto i : idx) k.emplace(data.laplacian.begin() + i * 10, data.laplacian.begin() + (i + 1) * 10);
    return k;
  };
  const auto tr = keys(sp.train), va = keys(sp.validation), te = keys(sp.test);
  for (const auto& k : va) EXPECT_EQ(tr.count(k), 0u);
  for (const auto& k : te) EXPECT_EQ(tr.count(k) + va.count(k), 0u);
  EXPECT_EQ(tr.size(), sp.graphs_train);
  EXPECT_EQ(te.size(), sp.graphs_test);
  const Split again = split_by_graph(data, 0.2, 0.2, 11);
  EXPECT_EQ(again.test, sp.test);
  const Split other = split_by_graph(data, 0.2, 0.2, 12);
  EXPECT_NE(other.test, sp.test);
}

TEST(Trainer, SoftTargetsCountEveryMinimumCardinalityFeasibleSet) {
  const TrainingData data = exact_labelled(7, 10, 4);
  const auto y = make_targets(data, TargetKind::min_cardinality_sets, 0.0);
  const int n = 7;
  std::vector<double> buf(data.input_size());
  for (std::size_t s = 0; s < data.size(); s += 3) {
    for (int i = 0; i < data.input_size(); ++i) buf[i] = data.laplacian[s * data.input_size() + i];
    const auto g = pinning::graph_from_laplacian_vector(buf.data(), buf.size());
    // Independent count with full eigen-solves over all 2^N subsets.
    std::vector<double> count(n, 0.0);
    double total = 0;
    for (unsigned m = 0; m < (1u << n); ++m) {
      if (__builtin_popcount(m) != data.cardinality[s]) continue;
      pinning::PinSet pins;
      for (int i = 0; i < n; ++i)
        if (m >> i & 1) pins.push_back(i);
      if (pinning::convergence_rate(g, pins, data.params) >= data.params.rho_star * (1 - 1e-12)) {
        total += 1;
        for (int a : pins) count[a] += 1;
      }
    }
    ASSERT_GT(total, 0);
    for (int i = 0; i < n; ++i) EXPECT_NEAR(y[s * n + i], count[i] / total, 1e-6) << "sample " << s;
  }
}

TEST(Trainer, ModelFileRoundTripAndHistory) {
  const TrainingData data = exact_labelled(8, 60, 5);
  TrainerConfig c = small_config();
  c.epochs = 5;
  const TrainResult r = train(data, c);
  fs::create_directories(PDMA_TEST_TMP);
  const fs::path p = fs::path(PDMA_TEST_TMP) / "trained.json";
  infer::save_model(r.model.value(), p);
  write_history_csv(r.history, history_path(p));
  const infer::Model back = infer::load_model(p);  // hash and test vectors verified
  EXPECT_EQ(back.training()["dataset"]["name"], "exact");
  EXPECT_EQ(back.training()["split"]["by"], "unique_graph");
  EXPECT_EQ(back.training()["seed"], 5);
  EXPECT_TRUE(fs::exists(fs::path(PDMA_TEST_TMP) / "trained.history.csv"));
  // Evaluation: certified decisions all feasible; figures within their ranges.
  EvaluateOptions eo;
  eo.latency_samples = 50;
  eo.solver_samples = 10;
  const EvaluationReport rep = evaluate(back, data, eo);
  EXPECT_EQ(rep.certified.feasible, 1.0);
  EXPECT_GE(rep.certified.cardinality_optimal, rep.raw.cardinality_optimal);
  EXPECT_GT(rep.certified_decision.p50, 0.0);
  EXPECT_FALSE(to_text(rep).empty());
  EXPECT_EQ(to_json(rep)["certified"]["samples"], data.size());
  // Every label is proven: the report compares with the optimum; one unproven label makes it the labeller.
  EXPECT_EQ(rep.labels_proven, data.size());
  EXPECT_EQ(to_json(rep)["reference"], "optimum");
  EXPECT_NE(to_text(rep).find("compared with the true optimum"), std::string::npos);
  TrainingData partly = data;
  partly.optimal[0] = 0;
  const EvaluationReport rep2 = evaluate(back, partly, eo);
  EXPECT_EQ(rep2.labels_proven, data.size() - 1);
  EXPECT_EQ(to_json(rep2)["reference"], "labeller");
  EXPECT_NE(to_text(rep2).find("against the labeller"), std::string::npos);
}

TEST(Evaluate, SolverTimeLimitEndsTheSolverTimingEarly) {
  const TrainingData data = exact_labelled(8, 40, 3);
  const infer::Model model = one_epoch_model(data);
  EvaluateOptions eo = quick_evaluation(30, 25);
  eo.solver_time_limit = 0.0;  // no limit: every requested graph
  EXPECT_EQ(evaluate(model, data, eo).exact_solver.samples, 25u);
  eo.solver_time_limit = 1e-300;  // spent by the first solve: no second one starts
  const EvaluationReport capped = evaluate(model, data, eo);
  EXPECT_EQ(capped.exact_solver.samples, 1u);
  EXPECT_NE(to_text(capped).find("exact solver (1 graph)"), std::string::npos);
  eo.solver_time_limit = -1.0;
  EXPECT_THROW(evaluate(model, data, eo), std::invalid_argument);
}

TEST(Evaluate, ReportsTheDecoderSettingsInUse) {
  // The unset rank-window settings resolved for N = 8 (<= 16 agents: 128 / 12), the given ones as given, the model's
  // threshold when none is given; in the JSON and the text.
  const TrainingData data = exact_labelled(8, 20, 5);
  const infer::Model model = one_epoch_model(data);
  EvaluateOptions eo = quick_evaluation(0, 0);
  eo.certified.rate_swaps = 2;
  eo.certified.swap_min_gain = 0.25;
  const EvaluationReport r = evaluate(model, data, eo);
  const nlohmann::json j = to_json(r)["decoder"];
  EXPECT_EQ(j["search_budget"], 128);
  EXPECT_EQ(j["rate_candidates"], 12);
  EXPECT_EQ(j["exchange_pairs"], infer::DecideOptions{}.exchange_pairs);
  EXPECT_EQ(j["rate_swaps"], 2);
  EXPECT_EQ(j["swap_min_gain"], 0.25);
  EXPECT_EQ(j["threshold"], static_cast<double>(model.threshold()));
  EXPECT_NE(to_text(r).find("search budget 128, rate candidates 12"), std::string::npos) << to_text(r);
}

TEST(Evaluate, LabelMarginsAgreeWithABruteForceAndFindSymmetricTies) {
  TrainingData data = exact_labelled(7, 6, 9);
  const std::size_t random_samples = data.size();
  // Rotating the label of a cycle, or any set of a complete graph, gives the same lambda_min: exact ties.
  pinning::Graph cycle(7), complete(7);
  for (int i = 0; i < 7; ++i) {
    cycle.add_edge(i, (i + 1) % 7);
    for (int j = i + 1; j < 7; ++j) complete.add_edge(i, j);
  }
  append_exact(data, cycle);
  append_exact(data, complete);
  TrainerConfig c = small_config();
  c.epochs = 2;
  const TrainResult trained = train(data, c);
  EvaluateOptions eo;
  eo.latency_samples = 0;
  const EvaluationReport rep = evaluate(trained.model.value(), data, eo);

  // Independent margins: a full eigen-solve of every set of the label's cardinality.
  const int n = 7;
  std::vector<double> margins, buf(data.input_size());
  for (std::size_t s = 0; s < data.size(); ++s) {
    for (int i = 0; i < data.input_size(); ++i) buf[i] = data.laplacian[s * data.input_size() + i];
    const auto g = pinning::graph_from_laplacian_vector(buf.data(), buf.size());
    pinning::PinSet label;
    for (int i = 0; i < n; ++i)
      if (data.pinning[s * n + i]) label.push_back(i);
    const double lam = pinning::lambda_min(g, label, data.params.pinning_gain);
    double second = -1e300;
    for (unsigned m = 0; m < (1u << n); ++m) {
      if (__builtin_popcount(m) != data.cardinality[s]) continue;
      pinning::PinSet pins;
      for (int i = 0; i < n; ++i)
        if (m >> i & 1) pins.push_back(i);
      if (pins != label) second = std::max(second, pinning::lambda_min(g, pins, data.params.pinning_gain));
    }
    margins.push_back(std::min(0.03, second > -1e300 ? (lam - second) / lam : 1.0));  // resolved up to 3%
  }
  EXPECT_LE(margins[random_samples], 1e-12);      // the cycle
  EXPECT_LE(margins[random_samples + 1], 1e-12);  // the complete graph
  ASSERT_EQ(rep.margins.samples, data.size());
  std::size_t ties = 0;
  for (double m : margins) ties += m <= 1e-12;
  EXPECT_NEAR(rep.margins.exact_ties, double(ties) / data.size(), 1e-12);
  std::vector<double> sorted = margins;
  std::sort(sorted.begin(), sorted.end());
  EXPECT_NEAR(rep.margins.median, sorted[sorted.size() / 2], 1e-9);
  std::size_t in_bins = 0, raw_exact = 0;
  double lower = 0;
  for (const auto& b : rep.margins.bins) {
    std::size_t expected = 0;
    for (double m : margins) expected += (m >= lower || lower == 0) && m < b.upper;
    // Margins within 1e-9 of a bin edge may fall either side between the two eigen-solvers.
    std::size_t edge = 0;
    for (double m : margins) edge += std::abs(m - b.upper) < 1e-9 || (lower > 0 && std::abs(m - lower) < 1e-9);
    EXPECT_LE(std::max(b.samples, expected) - std::min(b.samples, expected), edge) << "bin below " << b.upper;
    in_bins += b.samples;
    raw_exact += b.raw_exact;
    lower = b.upper;
  }
  EXPECT_EQ(in_bins, data.size());
  EXPECT_NEAR(double(raw_exact) / data.size(), rep.raw.exact_set, 1e-12);
  EXPECT_EQ(to_json(rep)["label_margins"]["samples"], data.size());
}

TEST(TrainerConfig, StrictJson) {
  auto err = [](const std::string& text) {
    try {
      (void)TrainerConfig::from_json(io::parse_json_text(text, "cfg.json"), "cfg.json");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_EQ(err(R"({"hidden": [64, 64], "epochs": 3, "schedule": {"kind": "step", "every": 2, "gamma": 0.5}})"), "");
  EXPECT_NE(err(R"({"hiden": [64]})").find("field 'hiden': unknown key"), std::string::npos);
  EXPECT_NE(err(R"({"epochs": 0})").find("field 'epochs'"), std::string::npos);
  EXPECT_NE(err(R"({"batch_size": "big"})").find("field 'batch_size': expected an integer"), std::string::npos);
  EXPECT_NE(err(R"({"schedule": {"kind": "warm"}})").find("field 'schedule.kind'"), std::string::npos);
  EXPECT_NE(err(R"({"target": {"kind": "label", "weight": 1}})").find("field 'target.weight'"), std::string::npos);
  EXPECT_NE(err(R"({"split": {"validation": 0.6, "test": 0.5}})").find("split.test"), std::string::npos);
  EXPECT_NE(err(R"({"activation": "gelu"})").find("field 'activation'"), std::string::npos);
  // Round trip of the full form.
  TrainerConfig c;
  c.hidden = {7, 9};
  c.schedule = Schedule::step;
  const auto back = TrainerConfig::from_json(c.to_json(), "x");
  EXPECT_EQ(back.to_json(), c.to_json());
}
