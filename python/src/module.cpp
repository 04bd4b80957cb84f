// pdma._pdma: the compiled half of the Python package `pdma` (python/pdma/__init__.py wraps it).
// Agents are 1-based on this surface, as in graph files and CLI output; the libraries are 0-based inside.
// Results are returned as JSON text or plain dicts with the keys `pdma <cmd> --json` prints, so that the Python
// answers and the CLI's are the same numbers. Bad input raises pdma.InputError (a ValueError) with the CLI's message.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "pdma/core/error.hpp"
#include "pdma/infer/decide.hpp"
#include "pdma/infer/model.hpp"
#include "pdma/microgrid/case.hpp"
#include "pdma/microgrid/modal.hpp"
#include "pdma/microgrid/model.hpp"
#include "pdma/microgrid/power_flow.hpp"
#include "pdma/microgrid/report.hpp"
#include "pdma/pinning/graph.hpp"
#include "pdma/pinning/rate.hpp"
#include "pdma/pinning/result_json.hpp"
#include "pdma/pinning/solver.hpp"
#include "pdma/pinning/topology.hpp"

namespace py = pybind11;
using pdma::InputError;
using namespace pdma::pinning;

namespace {

// 1-based (u, v) pairs -> a Graph; every problem is an InputError naming the pair.
Graph graph_from_pairs(int n_agents, const std::vector<std::pair<long long, long long>>& edges) {
  if (n_agents < 1 || n_agents > Graph::kMaxAgents)
    throw InputError("n_agents = " + std::to_string(n_agents) + ": expected 1.." + std::to_string(Graph::kMaxAgents));
  Graph g(n_agents);
  for (std::size_t i = 0; i < edges.size(); ++i) {
    const auto [u, v] = edges[i];
    const std::string where = "edges[" + std::to_string(i) + "] = (" + std::to_string(u) + ", " + std::to_string(v) + ")";
    if (u < 1 || u > n_agents || v < 1 || v > n_agents)
      throw InputError(where + ": agent ids are 1.." + std::to_string(n_agents));
    if (u == v) throw InputError(where + ": a self-loop");
    if (g.has_edge(static_cast<int>(u - 1), static_cast<int>(v - 1))) throw InputError(where + ": a duplicate link");
    g.add_edge(static_cast<int>(u - 1), static_cast<int>(v - 1));
  }
  return g;
}

std::vector<std::pair<int, int>> graph_pairs(const Graph& g) {
  std::vector<std::pair<int, int>> out;
  for (const Edge& e : g.edges()) out.emplace_back(e.u + 1, e.v + 1);
  return out;
}

double checked_gain(double v, const char* name) {
  if (!std::isfinite(v) || v <= 0.0)
    throw InputError(std::string(name) + " = " + std::to_string(v) + ": expected a finite value > 0");
  return v;
}

RateParams rate_params(double control_gain, double pinning_gain, double rho_star) {
  return RateParams(checked_gain(control_gain, "control_gain"), checked_gain(pinning_gain, "pinning_gain"),
                    checked_gain(rho_star, "rho_star"));
}

// 1-based ids -> a sorted 0-based PinSet; ids in 1..N, none twice.
PinSet pin_set(const std::vector<long long>& pins, int n) {
  std::vector<std::uint8_t> seen(n, 0);
  for (long long id : pins) {
    if (id < 1 || id > n) throw InputError("pins: agent " + std::to_string(id) + " out of range 1.." + std::to_string(n));
    if (seen[id - 1]) throw InputError("pins: agent " + std::to_string(id) + " listed twice");
    seen[id - 1] = 1;
  }
  PinSet s;
  for (int i = 0; i < n; ++i)
    if (seen[i]) s.push_back(i);
  return s;
}

// The keys of `pdma decide --json` (pinning 1-based).
py::dict result_dict(const PinningResult& r, const std::string& solver) {
  return py::module_::import("json").attr("loads")(pdma::pinning::result_json(r, solver).dump());
}

PinningResult solve_graph(const Graph& g, const std::string& solver, const RateParams& params, std::uint64_t seed,
                          double time_limit, std::int64_t node_limit) {
  const SolverKind kind = parse_solver_kind(solver);
  if (!std::isfinite(time_limit) || time_limit < 0.0)
    throw InputError("time_limit = " + std::to_string(time_limit) + ": expected seconds >= 0 (0 = run to proof)");
  if (node_limit < 0)
    throw InputError("node_limit = " + std::to_string(node_limit) + ": expected search nodes >= 0 (0 = run to proof)");
  if (kind != SolverKind::exact && (time_limit > 0.0 || node_limit > 0))
    throw InputError(std::string(time_limit > 0.0 ? "time_limit" : "node_limit") +
                     " budgets the exact solver; solver is '" + std::string(to_string(kind)) + "'");
  if (kind == SolverKind::exact) {
    ExactBudget budget;
    budget.time_limit_s = time_limit;
    budget.node_limit = node_limit;
    return ExactSolver(params, ExactSolver::kMaxAgents, budget).solve(g);
  }
  GaSettings ga;
  ga.seed = seed;
  return make_solver(kind, params, ga)->solve(g);
}

// A numpy array that must already be exactly what the C++ side reads: no conversion, no copy.
void check_array(const py::array& a, const py::dtype& want, const char* dtype_name, int ndim, const char* what) {
  if (!a.dtype().is(want))
    throw InputError(std::string(what) + ": dtype " + std::string(py::str(static_cast<py::handle>(a.dtype()))) + ", expected " + dtype_name +
                     " (convert with numpy.ascontiguousarray(x, dtype=numpy." + dtype_name + "))");
  if (a.ndim() != ndim)
    throw InputError(std::string(what) + ": " + std::to_string(a.ndim()) + " dimensions, expected " + std::to_string(ndim));
  if (!(a.flags() & py::array::c_style))
    throw InputError(std::string(what) + ": not C-contiguous (use numpy.ascontiguousarray)");
}

pdma::infer::Decoding parse_decoding(const std::string& s) {
  if (s == "certified") return pdma::infer::Decoding::certified;
  if (s == "raw") return pdma::infer::Decoding::raw;
  if (s == "guided_exact") return pdma::infer::Decoding::guided_exact;
  throw InputError("decoding = '" + s + "': expected certified, raw or guided_exact");
}

// A Model shared by its Deciders (they keep a pointer to it).
struct PyModel {
  std::shared_ptr<const pdma::infer::Model> model;
  std::string path;
};

// A Decider with the model it points into and a lock: Decider is one-thread-at-a-time, and decide_batch runs
// with the GIL released.
struct PyDecider {
  std::shared_ptr<const pdma::infer::Model> model;
  std::string model_path;
  pdma::infer::DecideOptions options;
  std::string decoding;
  std::unique_ptr<pdma::infer::Decider> decider;
  std::mutex lock;
};

// The decoder's figures beside the solver keys (what `pdma decide --model M --json` prints).
py::dict decision_dict(const PyDecider& d, const pdma::infer::Decision& r) {
  const RateParams& p = d.model->decision();
  py::dict out = result_dict(pdma::infer::as_pinning_result(r, p), "dnn");
  out["certified"] = r.certified;
  out["repaired"] = r.repaired;
  py::list scores;
  for (float s : r.scores) scores.append(static_cast<double>(s));
  out["scores"] = scores;
  out["decoding"] = d.decoding;
  out["threshold"] = static_cast<double>(d.options.threshold < 0 ? d.model->threshold() : d.options.threshold);
  out["model"] = d.model_path;
  return out;
}

// std::invalid_argument from a library is bad input too (the CLI exits 2 on it): both raise pdma.InputError.
void translate(std::exception_ptr p, PyObject* input_error) {
  try {
    if (p) std::rethrow_exception(p);
  } catch (const InputError& e) {
    PyErr_SetString(input_error, e.what());
  } catch (const std::invalid_argument& e) {
    PyErr_SetString(input_error, e.what());
  }
}

}  // namespace

PYBIND11_MODULE(_pdma, m) {
  m.doc() = "pdma: pinning decisions for distributed secondary control of islanded microgrids (compiled core)";

  static py::exception<InputError> input_error(m, "InputError", PyExc_ValueError);
  py::register_exception_translator([](std::exception_ptr p) { translate(p, input_error.ptr()); });

  // ---- graphs
  py::class_<Graph>(m, "Graph", "Undirected simple communication graph on agents 1..N (eqs. 26-27).")
      .def(py::init(&graph_from_pairs), py::arg("n_agents"), py::arg("edges") = std::vector<std::pair<long long, long long>>{},
           "Graph on n_agents agents with the given 1-based links (u, v).")
      .def_property_readonly("n_agents", &Graph::n_agents, "Number of agents N.")
      .def_property_readonly("n_edges", &Graph::n_edges, "Number of links.")
      .def_property_readonly("edges", &graph_pairs, "Links as sorted 1-based (u, v) pairs, u < v.")
      .def("has_edge", [](const Graph& g, int u, int v) {
             if (u < 1 || u > g.n_agents() || v < 1 || v > g.n_agents())
               throw InputError("has_edge: agent ids are 1.." + std::to_string(g.n_agents()));
             return g.has_edge(u - 1, v - 1);
           }, py::arg("u"), py::arg("v"), "Whether 1-based agents u and v are linked.")
      .def("degree", [](const Graph& g, int u) {
             if (u < 1 || u > g.n_agents()) throw InputError("degree: agent ids are 1.." + std::to_string(g.n_agents()));
             return g.degree(u - 1);
           }, py::arg("u"), "Degree of 1-based agent u.")
      .def("is_connected", &Graph::is_connected, "Whether the graph is connected.")
      .def("n_components", &Graph::n_components, "Number of connected components.")
      .def("laplacian", [](const Graph& g) {
             const int n = g.n_agents();
             py::array_t<double> out({n, n});
             Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(out.mutable_data(), n, n) =
                 g.laplacian();
             return out;
           }, "L = D - A (eq. 26) as an N x N float64 array.")
      .def("to_json", &graph_to_json, "Canonical graph-file JSON (1-based, edges sorted), one line.")
      .def_static("from_json", [](const std::string& text) { return parse_graph_json(text, "<string>"); },
                  py::arg("text"), "Graph from graph-file JSON text.")
      .def_static("load", &read_graph_file, py::arg("path"), "Reads a graph file (docs/formats.md).")
      .def("save", [](const Graph& g, const std::filesystem::path& p) { write_graph_file(g, p); }, py::arg("path"),
           "Writes a graph file.")
      .def("__eq__", [](const Graph& a, const Graph& b) { return a == b; })
      .def("__repr__", [](const Graph& g) {
        return "pdma.Graph(" + std::to_string(g.n_agents()) + " agents, " + std::to_string(g.n_edges()) + " links)";
      });

  m.def("laplacian_vector", [](const Graph& g, const py::object& dtype) {
        const py::dtype dt = py::dtype::from_args(dtype);
        const int d = laplacian_vector_size(g.n_agents());
        if (dt.is(py::dtype::of<float>())) {
          py::array_t<float> out(d);
          vectorize_laplacian(g, out.mutable_data());
          return py::array(out);
        }
        if (dt.is(py::dtype::of<double>())) {
          py::array_t<double> out(d);
          vectorize_laplacian(g, out.mutable_data());
          return py::array(out);
        }
        throw InputError("laplacian_vector: dtype " + std::string(py::str(static_cast<const py::handle&>(dt))) + ", expected float32 or float64");
      }, py::arg("graph"), py::arg("dtype") = py::dtype::of<double>(),
      "Upper triangle of L with the diagonal, row-major: N(N+1)/2 values (the DNN's input).");
  m.def("graph_from_laplacian_vector", [](const py::array& v) {
        check_array(v, py::dtype::of<double>(), "float64", 1, "laplacian vector");
        return graph_from_laplacian_vector(static_cast<const double*>(v.data()), static_cast<std::size_t>(v.size()));
      }, py::arg("vector"), "The graph whose vectorised Laplacian this is (float64, N(N+1)/2 values).");

  // ---- pinning decisions (problems (33)-(34)) and rates (eq. 30)
  m.def("_solve", [](const Graph& g, const std::string& solver, double control_gain, double pinning_gain,
                     double rho_star, std::uint64_t seed, double time_limit, std::int64_t node_limit) {
        const RateParams params = rate_params(control_gain, pinning_gain, rho_star);
        PinningResult r;
        {
          py::gil_scoped_release release;
          r = solve_graph(g, solver, params, seed, time_limit, node_limit);
        }
        return result_dict(r, std::string(to_string(parse_solver_kind(solver))));
      }, py::arg("graph"), py::arg("solver"), py::arg("control_gain"), py::arg("pinning_gain"), py::arg("rho_star"),
      py::arg("seed"), py::arg("time_limit"), py::arg("node_limit"),
      "Solves (33)-(34); the keys of `pdma decide --json`.");
  m.def("_rate", [](const Graph& g, const std::vector<long long>& pins, double control_gain, double pinning_gain,
                    double rho_star) {
        const RateParams params = rate_params(control_gain, pinning_gain, rho_star);
        return result_dict(evaluate_set(g, pin_set(pins, g.n_agents()), params), "given");
      }, py::arg("graph"), py::arg("pins"), py::arg("control_gain"), py::arg("pinning_gain"), py::arg("rho_star"),
      "Rate of a given set; the keys of `pdma decide --set ... --json`.");

  // ---- topologies (seeded exactly as `pdma topology`)
  m.def("_watts_strogatz", [](int n, int k, double p, std::uint64_t seed, bool connected, int max_tries) {
        Rng rng(seed);
        try {
          return connected ? connected_watts_strogatz(n, k, p, rng, max_tries) : watts_strogatz(n, k, p, rng);
        } catch (const std::invalid_argument& e) {
          throw InputError(std::string("topology ws: ") + e.what());
        } catch (const InputError&) {
          throw;
        } catch (const std::runtime_error& e) {
          throw InputError(std::string("topology ws: ") + e.what());
        }
      }, py::arg("n"), py::arg("k"), py::arg("p"), py::arg("seed"), py::arg("connected"), py::arg("max_tries"));
  m.def("_erdos_renyi", [](int n, double p, std::uint64_t seed) {
        Rng rng(seed);
        try {
          return erdos_renyi(n, p, rng);
        } catch (const std::invalid_argument& e) {
          throw InputError(std::string("topology er: ") + e.what());
        }
      }, py::arg("n"), py::arg("p"), py::arg("seed"));
  m.def("_barabasi_albert", [](int n, int mm, std::uint64_t seed) {
        Rng rng(seed);
        try {
          return barabasi_albert(n, mm, rng);
        } catch (const std::invalid_argument& e) {
          throw InputError(std::string("topology ba: ") + e.what());
        }
      }, py::arg("n"), py::arg("m"), py::arg("seed"));
  m.def("_degrade", [](const Graph& base, std::uint64_t seed, bool include_disconnected) {
        Rng rng(seed);
        std::vector<Edge> failed;
        std::vector<Graph> seq = disruption_sequence(base, rng, include_disconnected, failed);
        std::vector<std::pair<int, int>> links;
        for (const Edge& f : failed) links.emplace_back(f.u + 1, f.v + 1);
        return std::make_pair(std::move(seq), std::move(links));
      }, py::arg("graph"), py::arg("seed"), py::arg("include_disconnected"));

  // ---- models and the certified decoder
  py::class_<PyModel>(m, "Model", "A verified pinning MLP (model file format pinning-mlp v1).")
      .def_static("load", [](const std::filesystem::path& path, bool verify_hash, bool run_test_vectors) {
            pdma::infer::LoadOptions lo;
            lo.verify_hash = verify_hash;
            lo.run_test_vectors = run_test_vectors;
            PyModel pm;
            pm.model = std::make_shared<const pdma::infer::Model>(pdma::infer::load_model(path, lo));
            pm.path = path.string();
            return pm;
          }, py::arg("path"), py::arg("verify_hash") = true, py::arg("run_test_vectors") = true,
          "Reads and verifies a model file (hash, shapes, test vectors); pdma.InputError on any problem.")
      .def_property_readonly("n_agents", [](const PyModel& pm) { return pm.model->n_agents(); }, "N.")
      .def_property_readonly("input_size", [](const PyModel& pm) { return pm.model->input_size(); }, "N(N+1)/2.")
      .def_property_readonly("threshold", [](const PyModel& pm) { return pm.model->threshold(); }, "Decoder threshold.")
      .def_property_readonly("path", [](const PyModel& pm) { return pm.path; }, "File it was loaded from.")
      .def_property_readonly("control_gain", [](const PyModel& pm) { return pm.model->decision().control_gain; },
                             "Gc (1/s) the decisions are certified against.")
      .def_property_readonly("pinning_gain", [](const PyModel& pm) { return pm.model->decision().pinning_gain; },
                             "C the decisions are certified against.")
      .def_property_readonly("rho_star", [](const PyModel& pm) { return pm.model->decision().rho_star; },
                             "rho* (1/s) the decisions are certified against.")
      .def_property_readonly("parameter_count", [](const PyModel& pm) { return pm.model->parameter_count(); },
                             "Trainable parameters.")
      .def("to_json", [](const PyModel& pm) { return pdma::infer::model_to_json(*pm.model).dump(); },
           "The model file's JSON text (sha256 included).")
      .def("forward", [](const PyModel& pm, const py::array& x) {
            check_array(x, py::dtype::of<float>(), "float32", 2, "X");
            const auto& mdl = *pm.model;
            if (x.shape(1) != mdl.input_size())
              throw InputError("X: shape (" + std::to_string(x.shape(0)) + ", " + std::to_string(x.shape(1)) +
                               "), expected (B, " + std::to_string(mdl.input_size()) + ") for N = " +
                               std::to_string(mdl.n_agents()));
            const auto b = static_cast<std::size_t>(x.shape(0));
            py::array_t<float> out({static_cast<py::ssize_t>(b), static_cast<py::ssize_t>(mdl.n_agents())});
            const float* in = static_cast<const float*>(x.data());
            float* o = out.mutable_data();
            {
              py::gil_scoped_release release;
              std::vector<float> scratch(mdl.scratch_size());
              for (std::size_t i = 0; i < b; ++i)
                mdl.forward(in + i * mdl.input_size(), o + i * mdl.n_agents(), scratch.data());
            }
            return out;
          }, py::arg("X"), "Scores (B, N) float32 of raw vectorised Laplacians X (B, N(N+1)/2) float32.")
      .def("__repr__", [](const PyModel& pm) {
        return "pdma.Model(N = " + std::to_string(pm.model->n_agents()) + ", " +
               std::to_string(pm.model->parameter_count()) + " parameters, '" + pm.path + "')";
      });

  py::class_<PyDecider>(m, "Decider", "Certified DNN pinning decisions with one model (thread-safe; one lock).")
      .def(py::init([](const PyModel& pm, const std::string& decoding, std::optional<float> threshold,
                       std::optional<int> search_budget, std::optional<int> rate_candidates, int exchange_pairs,
                       int rate_swaps,
                       std::size_t max_batch, double swap_min_gain) {
             auto d = std::make_unique<PyDecider>();
             d->model = pm.model;
             d->model_path = pm.path;
             d->decoding = decoding;
             d->options.decoding = parse_decoding(decoding);
             if (threshold) {
               if (!std::isfinite(*threshold) || *threshold <= 0.0f || *threshold >= 1.0f)
                 throw InputError("threshold = " + std::to_string(*threshold) + ": expected a value in (0, 1)");
               d->options.threshold = *threshold;
             }
             if (search_budget && *search_budget < 0) throw InputError("search_budget: expected >= 0 or None");
             if (rate_candidates && *rate_candidates < 0) throw InputError("rate_candidates: expected >= 0 or None");
             if (exchange_pairs < 0) throw InputError("exchange_pairs: expected >= 0");
             if (rate_swaps < 0) throw InputError("rate_swaps: expected >= 0");
             if (!(swap_min_gain >= 0.0 && swap_min_gain < 1.0))
               throw InputError("swap_min_gain: expected a value in [0, 1)");
             if (max_batch < 1) throw InputError("max_batch: expected >= 1");
             d->options.search_budget = search_budget;
             d->options.rate_candidates = rate_candidates;
             d->options.exchange_pairs = exchange_pairs;
             d->options.rate_swaps = rate_swaps;
             d->options.swap_min_gain = swap_min_gain;
             d->decider = std::make_unique<pdma::infer::Decider>(*d->model, d->options, max_batch);
             return d;
           }), py::arg("model"), py::arg("decoding") = "certified", py::arg("threshold") = py::none(),
           py::arg("search_budget") = py::none(), py::arg("rate_candidates") = py::none(),
           py::arg("exchange_pairs") = pdma::infer::DecideOptions{}.exchange_pairs,
           py::arg("rate_swaps") = pdma::infer::DecideOptions{}.rate_swaps, py::arg("max_batch") = 256,
           py::arg("swap_min_gain") = pdma::infer::DecideOptions{}.swap_min_gain,
           "A decoder for `model` (certified, raw or guided_exact decoding; the defaults of `pdma decide --model`; "
           "search_budget / rate_candidates None: 128 / 12 up to 16 agents, 0 beyond).")
      .def("decide", [](PyDecider& d, const Graph& g) {
            std::lock_guard<std::mutex> hold(d.lock);
            return decision_dict(d, d.decider->decide(g));
          }, py::arg("graph"), "The decision for one graph: the keys of `pdma decide --model M --json`.")
      .def("decide_batch", [](PyDecider& d, const py::array& x) {
            check_array(x, py::dtype::of<float>(), "float32", 2, "X");
            const int n = d.model->n_agents(), dim = d.model->input_size();
            if (x.shape(1) != dim)
              throw InputError("X: shape (" + std::to_string(x.shape(0)) + ", " + std::to_string(x.shape(1)) +
                               "), expected (B, " + std::to_string(dim) + ") for N = " + std::to_string(n));
            const auto b = static_cast<py::ssize_t>(x.shape(0));
            py::array_t<std::uint8_t> pins({b, static_cast<py::ssize_t>(n)});
            py::array_t<double> lam(b), rate(b);
            py::array_t<bool> feas(b);
            const float* in = static_cast<const float*>(x.data());
            std::uint8_t* po = pins.mutable_data();
            double* lo = lam.mutable_data();
            double* ro = rate.mutable_data();
            bool* fo = feas.mutable_data();
            const double gc = d.model->decision().control_gain;
            {
              py::gil_scoped_release release;
              std::lock_guard<std::mutex> hold(d.lock);
              const std::size_t chunk = 1024;
              std::vector<pdma::infer::Decision> out(std::min<std::size_t>(chunk, static_cast<std::size_t>(b)));
              for (std::size_t s = 0; s < static_cast<std::size_t>(b); s += chunk) {
                const std::size_t c = std::min<std::size_t>(chunk, static_cast<std::size_t>(b) - s);
                d.decider->decide_batch(in + s * dim, c, std::span<pdma::infer::Decision>(out.data(), c));
                for (std::size_t i = 0; i < c; ++i) {
                  std::memcpy(po + (s + i) * n, out[i].mask.data(), static_cast<std::size_t>(n));
                  ro[s + i] = out[i].rate;
                  lo[s + i] = out[i].rate / gc;
                  fo[s + i] = out[i].feasible;
                }
              }
            }
            py::dict r;
            r["pins"] = pins;
            r["lambda_min"] = lam;
            r["rate"] = rate;
            r["feasible"] = feas;
            return r;
          }, py::arg("X"),
          "Decisions for B vectorised Laplacians X (B, N(N+1)/2) float32, C-contiguous, with the GIL released: "
          "{'pins': (B, N) uint8, 'lambda_min': (B,) float64, 'rate': (B,) float64, 'feasible': (B,) bool}.");

  // ---- microgrid cases: what `pdma powerflow --json` and `pdma modes --json` print, as JSON text
  m.def("_powerflow", [](const std::filesystem::path& path, const std::string& mode, double tolerance,
                         int max_iterations) {
        using namespace pdma::microgrid;
        const Case c = load_case(path);
        PowerFlowOptions opt;
        opt.mode = mode.empty() ? (c.control == ControlMode::Primary ? PowerFlowMode::Primary : PowerFlowMode::Secondary)
                                : parse_power_flow_mode(mode);
        if (!std::isfinite(tolerance) || tolerance <= 0) throw InputError("tolerance: expected a finite value > 0");
        if (max_iterations < 1 || max_iterations > 1000) throw InputError("max_iterations: expected 1..1000");
        opt.tolerance = tolerance;
        opt.max_iterations = max_iterations;
        PowerFlowResult r;
        {
          py::gil_scoped_release release;
          r = solve_power_flow(c, opt);
        }
        return power_flow_json(c, r).dump();
      }, py::arg("case"), py::arg("mode"), py::arg("tolerance"), py::arg("max_iterations"));
  m.def("_modes", [](const std::filesystem::path& path, const std::string& mode, int top) {
        using namespace pdma::microgrid;
        if (top < 1 || top > 20) throw InputError("top: expected 1..20");
        const Case c = load_case(path);
        const ControlMode cm = mode.empty() ? c.control : parse_control_mode(mode);
        nlohmann::json j;
        {
          py::gil_scoped_release release;
          OperatingPoint op = operating_point(c, cm);
          if (!op.ok())
            throw std::runtime_error(c.source + ": no steady state (" + op.equilibrium.message + ")");
          ModalAnalysis ma(*op.model, op.equilibrium.x);
          ma.compute();
          j = modes_report_json(c, cm, op, ma, top);
        }
        return j.dump();
      }, py::arg("case"), py::arg("mode"), py::arg("top"));
}
