// `pdma model import` / `pdma model export`: pinning MLPs to and from ONNX (pdma::interop). Parses arguments only.
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "command.hpp"
#include "pdma/core/error.hpp"
#include "pdma/core/json_reader.hpp"
#include "pdma/infer/model.hpp"
#include "pdma/interop/onnx.hpp"

// A named namespace, not an anonymous one: the pdma target is a unity build (cli/CMakeLists.txt).
namespace pdma::cli::model_cmd {

struct ImportArgs {
  std::string onnx, out, normalization;
  std::optional<double> control_gain, pinning_gain, rho_star;
  std::optional<float> threshold;
  int test_vectors = 8;
  std::uint64_t seed = 1;
};

struct ExportArgs {
  std::string model, onnx;
};

void run_import(const ImportArgs& a) {
  pdma::interop::OnnxImportOptions opt;
  if (!a.normalization.empty()) {
    // {"mean": [...], "std": [...]}: the input standardisation when the graph has none.
    const nlohmann::json j = pdma::io::read_json_file(a.normalization);
    pdma::io::ObjectReader r(j, a.normalization);
    opt.mean = r.get<std::vector<float>>("mean");
    opt.std = r.get<std::vector<float>>("std");
    r.finish();
    for (std::size_t i = 0; i < opt.std->size(); ++i)
      if (!((*opt.std)[i] > 0.0f))
        throw pdma::InputError(a.normalization + ": field 'std': entry " + std::to_string(i) + " is not > 0");
  }
  if (a.control_gain || a.pinning_gain || a.rho_star) {
    if (!(a.control_gain && a.pinning_gain && a.rho_star))
      throw pdma::InputError("--control-gain, --pinning-gain and --rho-star go together (the gains the model decides for)");
    try {
      opt.decision = pdma::pinning::RateParams(*a.control_gain, *a.pinning_gain, *a.rho_star);
    } catch (const std::invalid_argument& e) {
      throw pdma::InputError(std::string("model import: ") + e.what());
    }
  }
  opt.threshold = a.threshold;
  opt.test_vectors = a.test_vectors;
  opt.seed = a.seed;
  pdma::interop::OnnxImportReport rep;
  const pdma::infer::Model m = pdma::interop::import_onnx(a.onnx, opt, &rep);
  pdma::infer::save_model(m, a.out);
  std::string widths = std::to_string(m.input_size());
  for (const auto& l : m.layers()) widths += "-" + std::to_string(l.out);
  std::cout << "wrote " << a.out << ": N = " << m.n_agents() << ", layers " << widths << ", " << m.test_vectors().size()
            << " test vectors; from " << a.onnx << " (" << (rep.producer.empty() ? "unknown producer" : rep.producer)
            << ", opset " << rep.opset << ", " << rep.ops.size() << " nodes"
            << (rep.standardisation_in_graph ? ", standardisation in the graph" : "")
            << (rep.sigmoid_added ? ", outputs read as logits: sigmoid added" : "") << ")\n";
}

void run_export(const ExportArgs& a) {
  const pdma::infer::Model m = pdma::infer::load_model(a.model);
  pdma::interop::export_onnx(m, a.onnx);
  std::cout << "wrote " << a.onnx << ": ONNX opset 13, input 'laplacian' [batch, " << m.input_size()
            << "], output 'scores' [batch, " << m.n_agents() << "]\n";
}

const pdma::cli::Registration reg{"model", [](CLI::App& app) {
  auto* top = app.add_subcommand("model", "Pinning MLPs to and from ONNX");
  top->require_subcommand(1);

  auto ia = std::make_shared<ImportArgs>();
  auto* imp = top->add_subcommand("import", "ONNX feed-forward MLP -> self-verifying pdma model file");
  imp->add_option("--onnx", ia->onnx, "ONNX file (Gemm or MatMul+Add, Relu/Tanh/Sigmoid, optional Sub/Div input "
                                      "standardisation; Sigmoid or logits at the output)")->required();
  imp->add_option("--out", ia->out, "model file to write (JSON)")->required();
  imp->add_option("--normalization", ia->normalization,
                  "JSON {\"mean\": [...], \"std\": [...]}: the input standardisation when the graph has none");
  imp->add_option("--control-gain", ia->control_gain, "Gc (1/s) the decisions are certified against "
                                                      "(default: the file's pdma metadata, else 30)");
  imp->add_option("--pinning-gain", ia->pinning_gain, "C (default: the file's pdma metadata, else 1)");
  imp->add_option("--rho-star", ia->rho_star, "rho* (1/s) (default: the file's pdma metadata, else 10)");
  imp->add_option("--threshold", ia->threshold, "decoder score threshold (default: metadata, else 0.5)")
      ->check(CLI::Range(0.0f, 1.0f));
  imp->add_option("--test-vectors", ia->test_vectors, "test vectors computed by pdma and stored in the model")
      ->check(CLI::Range(1, 1000))->capture_default_str();
  imp->add_option("--seed", ia->seed, "seed of the test vectors' random graphs")->capture_default_str();
  imp->callback([ia] { run_import(*ia); });

  auto ea = std::make_shared<ExportArgs>();
  auto* exp = top->add_subcommand("export", "pdma model file -> ONNX (opset 13)");
  exp->add_option("--model", ea->model, "model file (JSON)")->required();
  exp->add_option("--onnx", ea->onnx, "ONNX file to write")->required();
  exp->callback([ea] { run_export(*ea); });
}};

}  // namespace pdma::cli::model_cmd
