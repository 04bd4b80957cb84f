// Trainer settings: validation and the strict JSON form (docs/formats.md, "Trainer configuration").
#include <stdexcept>
#include <string>
#include <string_view>

#include "pdma/core/error.hpp"
#include "pdma/core/json_reader.hpp"
#include "pdma/trainer/trainer.hpp"

namespace pdma::trainer {
namespace {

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
std::string_view to_string(Augment a) {
  switch (a) {
    case Augment::none: return "none";
    case Augment::random: return "random";
    case Augment::dihedral: return "dihedral";
  }
  return "?";
}

}  // namespace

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
  if (!(augment_probability >= 0 && augment_probability <= 1)) bad("augment.probability", "expected a value in [0, 1]");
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
          {"augment", {{"permutation", to_string(augment)}, {"probability", augment_probability}}},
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
  if (r.has("augment")) {
    auto s = r.object("augment");
    const auto kind = s.get<std::string>("permutation");
    if (kind == "none") c.augment = Augment::none;
    else if (kind == "random") c.augment = Augment::random;
    else if (kind == "dihedral") c.augment = Augment::dihedral;
    else s.fail("permutation", "expected \"none\", \"random\" or \"dihedral\", got \"" + kind + "\"");
    c.augment_probability = s.get_or("probability", c.augment_probability);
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

}  // namespace pdma::trainer
