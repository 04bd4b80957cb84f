#include "pdma/trainer/evaluate.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <span>
#include <sstream>
#include <stdexcept>
#include <vector>

#include <Eigen/Cholesky>

#include "pdma/core/error.hpp"
#include "pdma/pinning/graph.hpp"
#include "pdma/pinning/solver.hpp"

namespace pdma::trainer {
namespace {

using Clock = std::chrono::steady_clock;

Latency percentiles(std::vector<double> t) {
  Latency l;
  l.samples = t.size();
  if (t.empty()) return l;
  std::sort(t.begin(), t.end());
  auto at = [&](double q) { return t[std::min(t.size() - 1, static_cast<std::size_t>(q * (t.size() - 1) + 0.5))]; };
  l.p50 = at(0.5);
  l.p99 = at(0.99);
  double s = 0;
  for (double x : t) s += x;
  l.mean = s / t.size();
  return l;
}

/// Times solve(s) for s = 0, 1, ... < count, stopping early once the solves so far took limit_s seconds (> 0).
template <class Solve>
Latency time_solves(std::size_t count, double limit_s, Solve&& solve) {
  std::vector<double> t;
  t.reserve(count);
  double total = 0.0;
  for (std::size_t s = 0; s < count && !(limit_s > 0.0 && total >= limit_s); ++s) {
    const auto t0 = Clock::now();
    solve(s);
    t.push_back(std::chrono::duration<double>(Clock::now() - t0).count());
    total += t.back();
  }
  return percentiles(std::move(t));
}

bool same_set(const infer::Decision& d, const std::uint8_t* label, int n) {
  for (int i = 0; i < n; ++i)
    if ((d.mask[i] != 0) != (label[i] != 0)) return false;
  return true;
}

struct Accumulator {
  DecodingMetrics m;
  double ratio_sum = 0, ratio_opt_sum = 0;
  std::size_t opt = 0, exact = 0, feasible = 0, repaired = 0;
  double ratio_min = std::numeric_limits<double>::infinity();

  void add(const infer::Decision& d, const std::uint8_t* label, int k_label, double rate_label, int n) {
    const bool same = same_set(d, label, n);
    const int k = static_cast<int>(d.pinning.size());
    const bool card_opt = d.feasible && k <= k_label;
    const double ratio = rate_label > 0 ? d.rate / rate_label : 0.0;
    ++m.samples;
    exact += same;
    feasible += d.feasible;
    opt += card_opt;
    repaired += d.repaired;
    ratio_sum += ratio;
    ratio_min = std::min(ratio_min, ratio);
    if (card_opt) ratio_opt_sum += ratio;
    auto& row = m.by_cardinality[k_label];
    ++row.samples;
    row.exact += same;
    row.cardinality_optimal += card_opt;
    row.feasible += d.feasible;
    ++m.confusion[{k_label, k}];
  }
  DecodingMetrics done() {
    const double s = std::max<std::size_t>(1, m.samples);
    m.exact_set = exact / s;
    m.feasible = feasible / s;
    m.cardinality_optimal = opt / s;
    m.repaired = repaired / s;
    m.rate_ratio_mean = ratio_sum / s;
    m.rate_ratio_min = m.samples ? ratio_min : 0.0;
    m.rate_ratio_mean_card_optimal = opt ? ratio_opt_sum / opt : 0.0;
    return m;
  }
};

nlohmann::json metrics_json(const DecodingMetrics& m) {
  nlohmann::json by = nlohmann::json::array();
  for (const auto& [k, r] : m.by_cardinality)
    by.push_back({{"cardinality", k}, {"samples", r.samples},
                  {"exact_set", r.samples ? double(r.exact) / r.samples : 0.0},
                  {"cardinality_optimal", r.samples ? double(r.cardinality_optimal) / r.samples : 0.0},
                  {"feasible", r.samples ? double(r.feasible) / r.samples : 0.0}});
  nlohmann::json conf = nlohmann::json::array();
  for (const auto& [kk, c] : m.confusion) conf.push_back({{"label", kk.first}, {"decided", kk.second}, {"count", c}});
  return {{"samples", m.samples},
          {"exact_set", m.exact_set},
          {"cardinality_optimal", m.cardinality_optimal},
          {"feasible", m.feasible},
          {"repaired", m.repaired},
          {"rate_ratio_mean", m.rate_ratio_mean},
          {"rate_ratio_min", m.rate_ratio_min},
          {"rate_ratio_mean_cardinality_optimal", m.rate_ratio_mean_card_optimal},
          {"by_cardinality", by},
          {"cardinality_confusion", conf}};
}

// Margins of the labels among the sets of their cardinality (LabelMargins), and the exact-set accuracy of the raw
// and certified decisions per margin bin.
class MarginAccumulator {
 public:
  MarginAccumulator(int n, const pinning::RateParams& params)
      : n_(n), c_(params.pinning_gain), eval_(n, params), mask_(n), lap_(n, n), shifted_(n, n), llt_(n) {
    for (double u : {1e-3, 1e-2, kResolved, std::numeric_limits<double>::infinity()}) m_.bins.push_back({u, 0, 0, 0});
  }
  void add(std::span<const float> laplacian, const std::uint8_t* label, int k, bool raw_exact, bool cert_exact) {
    buf_.assign(laplacian.begin(), laplacian.end());
    const pinning::Graph g = pinning::graph_from_laplacian_vector(buf_.data(), buf_.size());
    eval_.set_graph(g);
    std::uint32_t label_bits = 0;
    for (int i = 0; i < n_; ++i) label_bits |= label[i] ? (1u << i) : 0u;
    const double lam = eval_.lambda_min(label);
    g.laplacian(lap_);
    // A set whose lambda_min is below (1 - kResolved) lam only needs a Cholesky test to be ruled out; the others
    // get an eigen-solve.
    const double screen = (1.0 - kResolved) * lam;
    double second = -std::numeric_limits<double>::infinity();
    std::size_t near = 0, feasible = 0;
    // Every k-subset of the n agents as a bit mask, in increasing order (Gosper's hack).
    for (std::uint32_t s = (1u << k) - 1; s < (1u << n_);) {
      for (int i = 0; i < n_; ++i) mask_[i] = (s >> i) & 1u;
      feasible += eval_.feasible(mask_.data());
      if (s != label_bits) {
        shifted_ = lap_;
        for (int i = 0; i < n_; ++i) shifted_(i, i) += (mask_[i] ? c_ : 0.0) - screen;
        if (llt_.compute(shifted_).info() == Eigen::Success) {
          const double l = eval_.lambda_min(mask_.data());
          second = std::max(second, l);
          near += l >= 0.99 * lam;
        }
      }
      const std::uint32_t c = s & (0u - s), r = s + c;
      s = (((r ^ s) >> 2) / c) | r;
    }
    const double margin = second >= screen ? std::min(kResolved, (lam - second) / lam) : kResolved;
    margins_.push_back(margin);
    ties_ += margin <= 1e-12;
    ties_disconnected_ += margin <= 1e-12 && !g.is_connected();
    near_ += near;
    feasible_ += feasible;
    for (auto& b : m_.bins)
      if (margin < b.upper) {
        ++b.samples;
        b.raw_exact += raw_exact;
        b.certified_exact += cert_exact;
        break;
      }
  }
  LabelMargins done() {
    m_.samples = margins_.size();
    if (m_.samples == 0) return m_;
    std::sort(margins_.begin(), margins_.end());
    m_.median = margins_[margins_.size() / 2];
    m_.exact_ties = double(ties_) / m_.samples;
    m_.exact_ties_disconnected = double(ties_disconnected_) / m_.samples;
    m_.mean_sets_within_1pct = double(near_) / m_.samples;
    m_.mean_feasible_sets = double(feasible_) / m_.samples;
    return m_;
  }

 private:
  static constexpr double kResolved = 3e-2;  // margins are resolved up to 3%; larger ones are reported as 3%
  int n_;
  double c_;
  pinning::RateEvaluator eval_;
  std::vector<std::uint8_t> mask_;
  Eigen::MatrixXd lap_, shifted_;
  Eigen::LLT<Eigen::MatrixXd> llt_;
  std::vector<double> buf_, margins_;
  std::size_t ties_ = 0, ties_disconnected_ = 0, near_ = 0, feasible_ = 0;
  LabelMargins m_;
};

nlohmann::json margins_json(const LabelMargins& m) {
  nlohmann::json bins = nlohmann::json::array();
  double lower = 0;
  for (const auto& b : m.bins) {
    bins.push_back({{"margin_from", lower},
                    {"margin_below", std::isfinite(b.upper) ? nlohmann::json(b.upper) : nlohmann::json(nullptr)},
                    {"samples", b.samples},
                    {"raw_exact_set", b.samples ? double(b.raw_exact) / b.samples : 0.0},
                    {"certified_exact_set", b.samples ? double(b.certified_exact) / b.samples : 0.0}});
    lower = b.upper;
  }
  return {{"samples", m.samples},          {"median", m.median},
          {"exact_ties", m.exact_ties},    {"exact_ties_disconnected", m.exact_ties_disconnected},
          {"mean_sets_within_1pct", m.mean_sets_within_1pct},
          {"mean_feasible_sets", m.mean_feasible_sets}, {"bins", bins}};
}

nlohmann::json latency_json(const Latency& l) {
  return {{"samples", l.samples}, {"p50_us", l.p50 * 1e6}, {"p99_us", l.p99 * 1e6}, {"mean_us", l.mean * 1e6}};
}

}  // namespace

EvaluationReport evaluate(const infer::Model& model, const TrainingData& data_in, const EvaluateOptions& options) {
  data_in.check();
  if (!std::isfinite(options.solver_time_limit) || options.solver_time_limit < 0.0)
    throw std::invalid_argument("EvaluateOptions.solver_time_limit: expected seconds >= 0 (0 = no limit), got " +
                                std::to_string(options.solver_time_limit));
  if (data_in.n_agents != model.n_agents())
    throw InputError("the dataset " + data_in.name + " has N = " + std::to_string(data_in.n_agents) +
                     " agents, the model " + model.source() + " is for N = " + std::to_string(model.n_agents()));
  const auto& mp = model.decision();
  const auto& dp = data_in.params;
  if (std::abs(mp.control_gain - dp.control_gain) > 1e-12 * dp.control_gain ||
      std::abs(mp.pinning_gain - dp.pinning_gain) > 1e-12 * dp.pinning_gain ||
      std::abs(mp.rho_star - dp.rho_star) > 1e-12 * dp.rho_star)
    throw InputError("the dataset " + data_in.name + " was labelled with other gains or rho* than the model " +
                     model.source() + " decides for");
  const int n = model.n_agents(), d = model.input_size();
  const std::size_t S = options.max_samples > 0 ? std::min(options.max_samples, data_in.size()) : data_in.size();
  EvaluationReport rep;
  rep.n_agents = n;
  rep.model = model.source();
  rep.dataset = data_in.name;

  infer::DecideOptions raw_opt = options.certified;
  raw_opt.decoding = infer::Decoding::raw;
  raw_opt.compute_rate = true;
  infer::DecideOptions cert_opt = options.certified;
  cert_opt.decoding = infer::Decoding::certified;
  cert_opt.compute_rate = true;
  infer::Decider raw(model, raw_opt), cert(model, cert_opt);
  rep.decoder = cert.options();
  if (rep.decoder.threshold < 0.0f) rep.decoder.threshold = model.threshold();
  Accumulator acc_raw, acc_cert;
  const bool margins = options.label_margins && n <= 12;
  MarginAccumulator acc_margin(n, model.decision());
  double bound_sum = 0;
  std::size_t certified_feasible = 0;
  std::vector<double> v64(d);
  auto add_bound = [&](std::span<const float> v, int k_label, const infer::Decision& c) {
    std::copy(v.begin(), v.end(), v64.begin());
    const int bound = pinning::cardinality_lower_bound(pinning::graph_from_laplacian_vector(v64.data(), v64.size()),
                                                       model.decision());
    auto& b = rep.lower_bound;
    b.label_mean += k_label;
    b.label_at_bound += k_label == bound;
    if (c.feasible) {
      ++certified_feasible;
      b.certified_mean += static_cast<double>(c.pinning.size());
      b.certified_at_bound += static_cast<int>(c.pinning.size()) == bound;
    }
    return static_cast<double>(bound);
  };
  for (std::size_t s = 0; s < S; ++s) {
    std::span<const float> v(data_in.laplacian.data() + s * d, d);
    const std::uint8_t* label = data_in.pinning.data() + s * n;
    const infer::Decision& r = raw.decide(v);
    const infer::Decision& c = cert.decide(v);
    acc_raw.add(r, label, data_in.cardinality[s], data_in.rate[s], n);
    acc_cert.add(c, label, data_in.cardinality[s], data_in.rate[s], n);
    if (margins && data_in.optimal[s])
      acc_margin.add(v, label, data_in.cardinality[s], same_set(r, label, n), same_set(c, label, n));
    rep.labels_proven += data_in.optimal[s] != 0;
    bound_sum += add_bound(v, data_in.cardinality[s], c);
  }
  if (S > 0) {
    auto& b = rep.lower_bound;
    b.samples = S;
    b.bound_mean = bound_sum / double(S);
    b.label_mean /= double(S);
    b.label_at_bound /= double(S);
    b.certified_mean = certified_feasible ? b.certified_mean / double(certified_feasible) : 0.0;
    b.certified_at_bound /= double(S);
  }
  rep.raw = acc_raw.done();
  rep.certified = acc_cert.done();
  rep.margins = acc_margin.done();

  const std::size_t T = std::min(options.latency_samples, S);
  if (T > 0) {
    std::vector<pinning::Graph> graphs;
    graphs.reserve(T);
    std::vector<double> buf(d);
    for (std::size_t s = 0; s < T; ++s) {
      for (int i = 0; i < d; ++i) buf[i] = data_in.laplacian[s * d + i];
      graphs.push_back(pinning::graph_from_laplacian_vector(buf.data(), buf.size()));
    }
    auto time_decider = [&](infer::Decider& dec) {
      std::vector<double> t(T);
      for (std::size_t s = 0; s < std::min<std::size_t>(T, 200); ++s) dec.decide(graphs[s]);  // warm-up
      for (std::size_t s = 0; s < T; ++s) {
        const auto t0 = Clock::now();
        dec.decide(graphs[s]);
        t[s] = std::chrono::duration<double>(Clock::now() - t0).count();
      }
      return percentiles(std::move(t));
    };
    infer::DecideOptions no_rate = cert_opt;
    no_rate.compute_rate = false;
    infer::Decider cert_no_rate(model, no_rate);
    rep.certified_decision = time_decider(cert);
    rep.certified_decision_no_rate = time_decider(cert_no_rate);
    rep.raw_decision = time_decider(raw);
    {
      std::vector<float> scratch(model.scratch_size()), out(n);
      std::vector<double> t(T);
      for (std::size_t s = 0; s < T; ++s) {
        const auto t0 = Clock::now();
        model.forward(data_in.laplacian.data() + s * d, out.data(), scratch.data());
        t[s] = std::chrono::duration<double>(Clock::now() - t0).count();
      }
      rep.forward = percentiles(std::move(t));
    }
    {
      infer::Decider batch(model, cert_opt, options.batch);
      std::vector<infer::Decision> out(T);
      batch.decide_batch(data_in.laplacian.data(), T, out);  // warm-up and sizing
      const auto t0 = Clock::now();
      batch.decide_batch(data_in.laplacian.data(), T, out);
      rep.batch_decisions_per_s = T / std::chrono::duration<double>(Clock::now() - t0).count();
    }
    const std::size_t G = data_in.labeler == "ga" ? std::min(options.ga_samples, T) : 0;
    if (G > 0) {
      const pinning::GaSolver ga(model.decision(), pinning::GaSettings{});
      rep.ga_solver = time_solves(G, options.solver_time_limit, [&](std::size_t s) {
        if (ga.solve(graphs[s], s).cardinality < 0) throw std::logic_error("unreachable");
      });
    }
    // Unbudgeted exact solves finish quickly to N = 24 on any graph; beyond, only where every label was proven
    // optimal (the labeller finished these graphs, so timing them ends too).
    const bool solves_finish = n <= 24 || rep.labels_proven == S;
    const std::size_t E = solves_finish ? std::min(options.solver_samples, T) : 0;
    if (E > 0) {
      const pinning::ExactSolver solver(model.decision());
      rep.exact_solver = time_solves(E, options.solver_time_limit, [&](std::size_t s) {
        if (solver.solve(graphs[s]).cardinality < 0) throw std::logic_error("unreachable");
      });
    }
  }
  return rep;
}

namespace {

// What the label columns are: the proven optimum when every evaluated label is proven, else the labeller's sets.
const char* reference_name(const EvaluationReport& r) {
  return r.raw.samples > 0 && r.labels_proven == r.raw.samples ? "optimum" : "labeller";
}

}  // namespace

nlohmann::json to_json(const EvaluationReport& r) {
  return {{"model", r.model},
          {"dataset", r.dataset},
          {"n_agents", r.n_agents},
          {"labels_proven", r.labels_proven},
          {"reference", reference_name(r)},
          {"decoder", {{"threshold", r.decoder.threshold},
                       {"search_budget", r.decoder.search_budget.value_or(0)},
                       {"rate_candidates", r.decoder.rate_candidates.value_or(0)},
                       {"exchange_pairs", r.decoder.exchange_pairs},
                       {"rate_swaps", r.decoder.rate_swaps},
                       {"swap_min_gain", r.decoder.swap_min_gain},
                       {"schur_tests", r.decoder.schur_tests}}},
          {"raw", metrics_json(r.raw)},
          {"certified", metrics_json(r.certified)},
          {"label_margins", margins_json(r.margins)},
          {"lower_bound", {{"samples", r.lower_bound.samples},
                           {"bound_mean", r.lower_bound.bound_mean},
                           {"label_mean", r.lower_bound.label_mean},
                           {"certified_mean", r.lower_bound.certified_mean},
                           {"label_at_bound", r.lower_bound.label_at_bound},
                           {"certified_at_bound", r.lower_bound.certified_at_bound}}},
          {"latency", {{"forward", latency_json(r.forward)},
                       {"certified_decision", latency_json(r.certified_decision)},
                       {"certified_decision_no_rate", latency_json(r.certified_decision_no_rate)},
                       {"raw_decision", latency_json(r.raw_decision)},
                       {"exact_solver", latency_json(r.exact_solver)},
                       {"ga_solver", latency_json(r.ga_solver)}}},
          {"batch_decisions_per_s", r.batch_decisions_per_s}};
}

std::string to_text(const EvaluationReport& r) {
  std::ostringstream o;
  char line[256];
  o << "model   " << r.model << "\ndataset " << r.dataset << " (N = " << r.n_agents << ", " << r.raw.samples
    << " samples)\n";
  if (std::string(reference_name(r)) == "optimum")
    o << "compared with the true optimum (all " << r.labels_proven << " labels proven optimal)\n\n";
  else
    o << "compared against the labeller (" << r.labels_proven << " of " << r.raw.samples
      << " labels proven optimal): \"optimal\" below means as good as the label\n\n";
  const infer::DecideOptions& dec = r.decoder;
  std::snprintf(line, sizeof line,
                "certified decoding: threshold %.3g, search budget %d, rate candidates %d, exchange pairs %d, "
                "rate swaps %d (ending at a gain below %g)\n\n",
                static_cast<double>(dec.threshold), dec.search_budget.value_or(0), dec.rate_candidates.value_or(0),
                dec.exchange_pairs, dec.rate_swaps, dec.swap_min_gain);
  o << line;
  o << "                         raw        certified\n";
  auto row = [&](const char* name, double a, double b) {
    std::snprintf(line, sizeof line, "  %-22s %8.4f   %8.4f\n", name, a, b);
    o << line;
  };
  row("exact set", r.raw.exact_set, r.certified.exact_set);
  row("cardinality optimal", r.raw.cardinality_optimal, r.certified.cardinality_optimal);
  row("feasible", r.raw.feasible, r.certified.feasible);
  row("rate ratio mean", r.raw.rate_ratio_mean, r.certified.rate_ratio_mean);
  row("rate ratio min", r.raw.rate_ratio_min, r.certified.rate_ratio_min);
  row("repaired", r.raw.repaired, r.certified.repaired);
  if (r.lower_bound.samples) {
    const auto& b = r.lower_bound;
    std::snprintf(line, sizeof line,
                  "\nagainst the proven lower bound on k* (components: Rayleigh and Weyl), mean %.3f pins:\n"
                  "  label cardinality mean %.3f (at the bound %.4f), certified %.3f (at the bound %.4f)\n",
                  b.bound_mean, b.label_mean, b.label_at_bound, b.certified_mean, b.certified_at_bound);
    o << line;
  }
  o << "\nper label cardinality (raw exact / raw feasible | certified card-optimal / certified exact)\n";
  for (const auto& [k, c] : r.certified.by_cardinality) {
    const auto& rr = r.raw.by_cardinality.at(k);
    std::snprintf(line, sizeof line, "  k=%-3d %8zu samples   %.4f / %.4f | %.4f / %.4f\n", k, c.samples,
                  double(rr.exact) / rr.samples, double(rr.feasible) / rr.samples,
                  double(c.cardinality_optimal) / c.samples, double(c.exact) / c.samples);
    o << line;
  }
  auto confusion = [&](const char* name, const DecodingMetrics& m) {
    o << "\ncardinality confusion, " << name << " (rows: label, columns: decided)\n";
    int kmax = 0;
    for (const auto& [kk, c] : m.confusion) kmax = std::max({kmax, kk.first, kk.second});
    o << "       ";
    for (int k = 0; k <= kmax; ++k) {
      std::snprintf(line, sizeof line, "%8d", k);
      o << line;
    }
    o << "\n";
    for (const auto& [k, row_] : m.by_cardinality) {
      std::snprintf(line, sizeof line, "  %-4d ", k);
      o << line;
      for (int j = 0; j <= kmax; ++j) {
        auto it = m.confusion.find({k, j});
        std::snprintf(line, sizeof line, "%8zu", it == m.confusion.end() ? std::size_t{0} : it->second);
        o << line;
      }
      o << "\n";
    }
  };
  confusion("raw", r.raw);
  confusion("certified", r.certified);
  if (r.margins.samples) {
    const auto& m = r.margins;
    std::snprintf(line, sizeof line,
                  "\nlabel margins over the sets of the label's cardinality (%zu samples): median %.4f, exact ties "
                  "%.4f (%.4f on disconnected graphs),\n  other sets within 1%% of the label's lambda_min %.2f on average, feasible sets %.2f\n",
                  m.samples, m.median, m.exact_ties, m.exact_ties_disconnected, m.mean_sets_within_1pct, m.mean_feasible_sets);
    o << line << "  margin              samples   share   raw exact   certified exact\n";
    double lower = 0;
    for (const auto& b : m.bins) {
      char range[40];
      if (std::isfinite(b.upper)) std::snprintf(range, sizeof range, "[%g, %g)", lower, b.upper);
      else std::snprintf(range, sizeof range, ">= %g", lower);
      std::snprintf(line, sizeof line, "  %-18s %8zu  %6.3f    %8.4f    %8.4f\n", range, b.samples,
                    double(b.samples) / m.samples, b.samples ? double(b.raw_exact) / b.samples : 0.0,
                    b.samples ? double(b.certified_exact) / b.samples : 0.0);
      o << line;
      lower = b.upper;
    }
  }
  if (r.certified_decision.samples) {
    o << "\nlatency (one core, " << r.certified_decision.samples << " graphs)      p50 (us)   p99 (us)\n";
    auto lat = [&](const char* name, const Latency& l) {
      std::snprintf(line, sizeof line, "  %-32s %9.3f  %9.3f\n", name, l.p50 * 1e6, l.p99 * 1e6);
      o << line;
    };
    lat("forward pass", r.forward);
    lat("certified decision", r.certified_decision);
    lat("certified decision, no rate", r.certified_decision_no_rate);
    lat("raw decision", r.raw_decision);
    // The solvers are timed on the first graphs only (solver_samples, ga_samples, solver_time_limit).
    char name[64];
    if (r.exact_solver.samples) {
      std::snprintf(name, sizeof name, "exact solver (%zu graph%s)", r.exact_solver.samples,
                    r.exact_solver.samples == 1 ? "" : "s");
      lat(name, r.exact_solver);
    }
    if (r.ga_solver.samples) {
      std::snprintf(name, sizeof name, "GA, the labeller (%zu graph%s)", r.ga_solver.samples,
                    r.ga_solver.samples == 1 ? "" : "s");
      lat(name, r.ga_solver);
    }
    std::snprintf(line, sizeof line, "  batch throughput (certified)     %.0f decisions/s\n", r.batch_decisions_per_s);
    o << line;
    if (r.certified_decision.p50 > 0 && r.ga_solver.samples) {
      std::snprintf(line, sizeof line, "  GA / certified decision (p50): %.0fx\n",
                    r.ga_solver.p50 / r.certified_decision.p50);
      o << line;
    }
    if (r.certified_decision.p50 > 0 && r.exact_solver.samples) {
      std::snprintf(line, sizeof line, "  exact solver / certified decision (p50): %.0fx\n",
                    r.exact_solver.p50 / r.certified_decision.p50);
      o << line;
    }
  }
  return o.str();
}

}  // namespace pdma::trainer
