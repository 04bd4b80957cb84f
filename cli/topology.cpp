// `pdma topology`: seeded random communication graphs (Watts-Strogatz, Erdos-Renyi, Barabasi-Albert) and the
// link-failure (disruption) sequence of a graph. Output: a graph file, or a disruption file (docs/formats.md).
#include <cstdio>
#include <fstream>
#include <iostream>
#include <string>

#include <nlohmann/json.hpp>

#include "command.hpp"
#include "pdma/core/error.hpp"
#include "pdma/pinning/topology.hpp"

// A named namespace, not an anonymous one: the pdma target is a unity build (cli/CMakeLists.txt).
namespace pdma::cli::topology_cmd {

using namespace pdma::pinning;

void emit(const std::string& text, const std::string& output) {
  if (output.empty() || output == "-") {
    std::cout << text << "\n";
    return;
  }
  const std::string tmp = output + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw pdma::InputError(output + ": cannot be opened for writing");
    out << text << "\n";
    if (!out.flush()) throw pdma::InputError(output + ": write failed");
  }
  if (std::rename(tmp.c_str(), output.c_str()) != 0) throw pdma::InputError(output + ": cannot be written");
}

// Library argument errors (std::invalid_argument) become exit-2 input errors naming the subcommand.
template <class F>
auto as_input(const char* what, F&& f) {
  try {
    return f();
  } catch (const std::invalid_argument& e) {
    throw pdma::InputError(std::string(what) + ": " + e.what());
  } catch (const std::runtime_error& e) {
    if (dynamic_cast<const pdma::InputError*>(&e)) throw;
    throw pdma::InputError(std::string(what) + ": " + e.what());
  }
}

struct Common {
  int n = 10;
  std::uint64_t seed = 1;
  std::string output;
};

void add_common(CLI::App* sub, Common& c) {
  sub->add_option("--n", c.n, "number of agents")->capture_default_str();
  sub->add_option("--seed", c.seed, "random seed (the graph depends only on the seed and the settings)")->capture_default_str();
  sub->add_option("-o,--output", c.output, "output file (default: standard output)");
}

const pdma::cli::Registration reg{"topology", [](CLI::App& app) {
  auto* top = app.add_subcommand("topology", "Random communication graphs and disruption sequences");
  top->require_subcommand(1);

  struct Ws : Common { int k = 4; double p = 0.3; bool connected = false; int tries = 1000; };
  auto ws = std::make_shared<Ws>();
  auto* w = top->add_subcommand("ws", "Watts-Strogatz small world (networkx's watts_strogatz_graph procedure)");
  add_common(w, *ws);
  w->add_option("--k", ws->k, "each agent linked to its k nearest ring neighbours (even)")->capture_default_str();
  w->add_option("--p", ws->p, "rewiring probability")->capture_default_str();
  w->add_flag("--connected", ws->connected, "redraw until connected");
  w->add_option("--max-tries", ws->tries, "redraws allowed with --connected")->capture_default_str();
  w->callback([ws] {
    Rng rng(ws->seed);
    const Graph g = as_input("topology ws", [&] {
      return ws->connected ? connected_watts_strogatz(ws->n, ws->k, ws->p, rng, ws->tries)
                           : watts_strogatz(ws->n, ws->k, ws->p, rng);
    });
    emit(graph_to_json(g), ws->output);
  });

  struct Er : Common { double p = 0.4; };
  auto er = std::make_shared<Er>();
  auto* e = top->add_subcommand("er", "Erdos-Renyi G(n, p)");
  add_common(e, *er);
  e->add_option("--p", er->p, "link probability")->capture_default_str();
  e->callback([er] {
    Rng rng(er->seed);
    emit(graph_to_json(as_input("topology er", [&] { return erdos_renyi(er->n, er->p, rng); })), er->output);
  });

  struct Ba : Common { int m = 2; };
  auto ba = std::make_shared<Ba>();
  auto* b = top->add_subcommand("ba", "Barabasi-Albert preferential attachment");
  add_common(b, *ba);
  b->add_option("--m", ba->m, "links of every new agent")->capture_default_str();
  b->callback([ba] {
    Rng rng(ba->seed);
    emit(graph_to_json(as_input("topology ba", [&] { return barabasi_albert(ba->n, ba->m, rng); })), ba->output);
  });

  struct Degrade { std::string graph; std::uint64_t seed = 1; bool include = false; std::string output; };
  auto dg = std::make_shared<Degrade>();
  auto* d = top->add_subcommand("degrade", "Disruption sequence: random links fail one at a time until the graph splits");
  d->add_option("--graph", dg->graph, "graph file")->required();
  d->add_option("--seed", dg->seed, "random seed")->capture_default_str();
  d->add_flag("--include-disconnected", dg->include, "also write the first disconnected graph");
  d->add_option("-o,--output", dg->output, "output file (default: standard output)");
  d->callback([dg] {
    const Graph base = read_graph_file(dg->graph);
    Rng rng(dg->seed);
    std::vector<Edge> failed;
    const auto seq = disruption_sequence(base, rng, dg->include, failed);
    nlohmann::json j;
    j["source"] = dg->graph;
    j["seed"] = dg->seed;
    j["include_disconnected"] = dg->include;
    nlohmann::json links = nlohmann::json::array();
    for (const Edge& f : failed) links.push_back({f.u + 1, f.v + 1});
    j["failed_links"] = links;
    nlohmann::json graphs = nlohmann::json::array();
    for (const Graph& g : seq) graphs.push_back(nlohmann::json::parse(graph_to_json(g)));
    j["graphs"] = graphs;
    emit(j.dump(), dg->output);
  });
}};

}  // namespace pdma::cli::topology_cmd
