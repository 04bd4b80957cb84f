// pdma::interop: ONNX export and import of the pinning MLP. Expectations are independent of the importer: a model
// built here, the ONNX protobuf read back field by field, and the MLP evaluated in double precision by hand.
#include <gtest/gtest.h>

#include <onnx/onnx_pb.h>

#include <cmath>
#include <filesystem>
#include <cstring>
#include <fstream>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "pdma/core/error.hpp"
#include "pdma/infer/model.hpp"
#include "pdma/interop/onnx.hpp"
#include "pdma/pinning/graph.hpp"
#include "pdma/pinning/random.hpp"
#include "pdma/pinning/topology.hpp"

namespace {

using pdma::infer::Activation;
using pdma::infer::DenseLayer;
using pdma::infer::Model;

DenseLayer random_layer(int in, int out, Activation act, std::mt19937& rng) {
  std::normal_distribution<float> nd(0.0f, 0.4f);
  DenseLayer l;
  l.in = in;
  l.out = out;
  l.activation = act;
  for (int i = 0; i < in * out; ++i) l.weight.push_back(nd(rng));
  for (int i = 0; i < out; ++i) l.bias.push_back(nd(rng));
  return l;
}

Model small_model(int n, std::uint32_t seed, pdma::pinning::RateParams params = {}) {
  std::mt19937 rng(seed);
  const int d = pdma::pinning::laplacian_vector_size(n);
  std::vector<float> mean(d), stdv(d);
  std::uniform_real_distribution<float> u(0.1f, 2.0f);
  for (int i = 0; i < d; ++i) {
    mean[i] = u(rng) - 1.0f;
    stdv[i] = u(rng);
  }
  std::vector<DenseLayer> layers = {random_layer(d, 12, Activation::relu, rng), random_layer(12, 7, Activation::tanh, rng),
                                    random_layer(7, n, Activation::sigmoid, rng)};
  return Model(n, mean, stdv, layers, params, 0.45f);
}

// act(W x + b) layer by layer on (x - mean) / std, in double.
std::vector<double> reference_forward(const Model& m, const std::vector<float>& x, bool sigmoid_last = true) {
  std::vector<double> h(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) h[i] = (x[i] - double(m.mean()[i])) / double(m.std()[i]);
  for (std::size_t li = 0; li < m.layers().size(); ++li) {
    const DenseLayer& l = m.layers()[li];
    std::vector<double> y(l.out);
    for (int o = 0; o < l.out; ++o) {
      double s = l.bias[o];
      for (int k = 0; k < l.in; ++k) s += double(l.weight[std::size_t(o) * l.in + k]) * h[k];
      const Activation a = li + 1 == m.layers().size() && sigmoid_last ? Activation::sigmoid : l.activation;
      y[o] = a == Activation::relu ? std::max(0.0, s) : a == Activation::tanh ? std::tanh(s)
             : a == Activation::sigmoid ? 1.0 / (1.0 + std::exp(-s)) : s;
    }
    h = y;
  }
  return h;
}

std::vector<std::vector<float>> inputs(int n, int count) {
  std::vector<std::vector<float>> out;
  pdma::pinning::Rng rng(99);
  for (int i = 0; i < count; ++i) {
    const auto g = pdma::pinning::erdos_renyi(n, 0.5, rng);
    std::vector<float> v(pdma::pinning::laplacian_vector_size(n));
    pdma::pinning::vectorize_laplacian(g, v.data());
    out.push_back(v);
  }
  return out;
}

std::vector<float> forward(const Model& m, const std::vector<float>& x) {
  std::vector<float> y(m.n_agents()), scratch(m.scratch_size());
  m.forward(x.data(), y.data(), scratch.data());
  return y;
}

TEST(Onnx, ExportWritesTheDocumentedGraph) {
  const Model m = small_model(5, 1, pdma::pinning::RateParams(20.0, 2.0, 8.0));
  onnx::ModelProto p;
  ASSERT_TRUE(p.ParseFromString(pdma::interop::export_onnx_bytes(m)));
  ASSERT_EQ(p.opset_import_size(), 1);
  EXPECT_EQ(p.opset_import(0).version(), 13);
  EXPECT_EQ(p.producer_name(), "pdma");
  const auto& g = p.graph();
  std::vector<std::string> ops;
  for (const auto& nd : g.node()) ops.push_back(nd.op_type());
  EXPECT_EQ(ops, (std::vector<std::string>{"Sub", "Div", "Gemm", "Relu", "Gemm", "Tanh", "Gemm", "Sigmoid"}));
  ASSERT_EQ(g.input_size(), 1);
  EXPECT_EQ(g.input(0).name(), "laplacian");
  EXPECT_EQ(g.input(0).type().tensor_type().shape().dim(1).dim_value(), 15);
  EXPECT_EQ(g.output(0).name(), "scores");
  EXPECT_EQ(g.output(0).type().tensor_type().shape().dim(1).dim_value(), 5);
  std::map<std::string, std::string> meta;
  for (const auto& kv : p.metadata_props()) meta[kv.key()] = kv.value();
  EXPECT_EQ(meta["pdma.control_gain"], "20");
  EXPECT_EQ(meta["pdma.pinning_gain"], "2");
  EXPECT_EQ(meta["pdma.rho_star"], "8");
  EXPECT_EQ(meta["pdma.threshold"], "0.44999998807907104");
  // The first Gemm's weight is W as stored ([out, in], transB = 1), little-endian float32.
  for (const auto& t : g.initializer())
    if (t.name() == "layer0.weight") {
      ASSERT_EQ(t.dims_size(), 2);
      EXPECT_EQ(t.dims(0), 12);
      EXPECT_EQ(t.dims(1), 15);
      ASSERT_EQ(t.raw_data().size(), 4u * 12 * 15);
      float w01;
      std::memcpy(&w01, t.raw_data().data() + 4, 4);
      EXPECT_EQ(w01, m.layers()[0].weight[1]);
    }
}

TEST(Onnx, RoundTripKeepsEveryWeightAndTheGains) {
  const Model m = small_model(6, 2, pdma::pinning::RateParams(25.0, 1.5, 9.0));
  pdma::interop::OnnxImportReport rep;
  const Model back = pdma::interop::import_onnx_bytes(pdma::interop::export_onnx_bytes(m), "<mem>", {}, &rep);
  EXPECT_EQ(back.mean(), m.mean());
  EXPECT_EQ(back.std(), m.std());
  ASSERT_EQ(back.layers().size(), m.layers().size());
  for (std::size_t i = 0; i < m.layers().size(); ++i) {
    EXPECT_EQ(back.layers()[i].weight, m.layers()[i].weight);
    EXPECT_EQ(back.layers()[i].bias, m.layers()[i].bias);
    EXPECT_EQ(back.layers()[i].activation, m.layers()[i].activation);
  }
  EXPECT_EQ(back.decision().control_gain, 25.0);
  EXPECT_EQ(back.decision().pinning_gain, 1.5);
  EXPECT_EQ(back.decision().rho_star, 9.0);
  EXPECT_EQ(back.threshold(), 0.45f);
  EXPECT_TRUE(rep.standardisation_in_graph);
  EXPECT_FALSE(rep.sigmoid_added);
  EXPECT_EQ(rep.producer.rfind("pdma", 0), 0u);
  // Self-verifying: 8 test vectors by pdma, reproduced exactly, and a saved file loads with full verification.
  EXPECT_EQ(back.test_vectors().size(), 8u);
  EXPECT_EQ(back.test_vector_error(), 0.0);
  const auto dir = std::filesystem::path(PDMA_TEST_TMP) / "interop";
  std::filesystem::create_directories(dir);
  pdma::infer::save_model(back, dir / "m.json");
  const Model loaded = pdma::infer::load_model(dir / "m.json");
  for (const auto& x : inputs(6, 20)) EXPECT_EQ(forward(loaded, x), forward(m, x));
}

TEST(Onnx, ImportedScoresEqualADoublePrecisionReference) {
  const Model m = small_model(7, 3);
  const Model back = pdma::interop::import_onnx_bytes(pdma::interop::export_onnx_bytes(m), "<mem>");
  for (const auto& x : inputs(7, 50)) {
    const auto got = forward(back, x);
    const auto want = reference_forward(m, x);
    for (int i = 0; i < 7; ++i) EXPECT_NEAR(got[i], want[i], 1e-6);
  }
}

// The same network as MatMul + Add (W as [in, out]) and with logits at the output (no Sigmoid node).
TEST(Onnx, MatMulAddAndLogitsOutput) {
  const Model m = small_model(4, 4);
  onnx::ModelProto p;
  ASSERT_TRUE(p.ParseFromString(pdma::interop::export_onnx_bytes(m)));
  auto* g = p.mutable_graph();
  onnx::GraphProto ng;
  ng.CopyFrom(*g);
  ng.clear_node();
  for (const auto& nd : g->node()) {
    if (nd.op_type() == "Gemm") {
      // transpose the initializer in place, then MatMul + Add
      const std::string w = nd.input(1);
      for (auto& t : *ng.mutable_initializer())
        if (t.name() == w) {
          const int out = int(t.dims(0)), in = int(t.dims(1));
          std::string raw(t.raw_data().size(), '\0');
          for (int o = 0; o < out; ++o)
            for (int k = 0; k < in; ++k) std::memcpy(&raw[4 * (std::size_t(k) * out + o)], &t.raw_data()[4 * (std::size_t(o) * in + k)], 4);
          t.set_raw_data(raw);
          t.set_dims(0, in);
          t.set_dims(1, out);
        }
      auto* mm = ng.add_node();
      mm->set_op_type("MatMul");
      mm->add_input(nd.input(0));
      mm->add_input(w);
      mm->add_output(nd.output(0) + ".mm");
      auto* add = ng.add_node();
      add->set_op_type("Add");
      add->add_input(nd.input(2));  // bias first: Add is commutative
      add->add_input(nd.output(0) + ".mm");
      add->add_output(nd.output(0));
    } else if (nd.op_type() == "Sigmoid") {
      auto* id = ng.add_node();
      id->set_op_type("Identity");
      id->add_input(nd.input(0));
      id->add_output(nd.output(0));
    } else {
      ng.add_node()->CopyFrom(nd);
    }
  }
  g->CopyFrom(ng);
  std::string bytes;
  ASSERT_TRUE(p.SerializeToString(&bytes));
  pdma::interop::OnnxImportReport rep;
  const Model back = pdma::interop::import_onnx_bytes(bytes, "<mem>", {}, &rep);
  EXPECT_TRUE(rep.sigmoid_added);
  for (std::size_t i = 0; i < m.layers().size(); ++i) {
    EXPECT_EQ(back.layers()[i].weight, m.layers()[i].weight);
    EXPECT_EQ(back.layers()[i].bias, m.layers()[i].bias);
  }
  for (const auto& x : inputs(4, 20)) EXPECT_EQ(forward(back, x), forward(m, x));
}

TEST(Onnx, StandardisationFromOptions) {
  const Model m = small_model(3, 5);
  onnx::ModelProto p;
  ASSERT_TRUE(p.ParseFromString(pdma::interop::export_onnx_bytes(m)));
  pdma::interop::OnnxImportOptions opt;
  opt.mean = m.mean();
  opt.std = m.std();
  std::string bytes;
  ASSERT_TRUE(p.SerializeToString(&bytes));
  try {
    (void)pdma::interop::import_onnx_bytes(bytes, "<mem>", opt);
    FAIL() << "expected a refusal: standardisation in the graph and in the options";
  } catch (const pdma::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("a standardisation was given too"), std::string::npos);
  }
  // Without the Sub/Div nodes, the options supply it.
  auto* g = p.mutable_graph();
  onnx::GraphProto ng;
  ng.CopyFrom(*g);
  ng.clear_node();
  for (const auto& nd : g->node())
    if (nd.op_type() != "Sub" && nd.op_type() != "Div") ng.add_node()->CopyFrom(nd);
  ng.mutable_node(0)->set_input(0, "laplacian");
  g->CopyFrom(ng);
  ASSERT_TRUE(p.SerializeToString(&bytes));
  const Model back = pdma::interop::import_onnx_bytes(bytes, "<mem>", opt);
  for (const auto& x : inputs(3, 10)) EXPECT_EQ(forward(back, x), forward(m, x));
  opt.mean->pop_back();
  EXPECT_THROW((void)pdma::interop::import_onnx_bytes(bytes, "<mem>", opt), pdma::InputError);
}

// Strings from the file (producer, node names) reach messages and the model's JSON only as printable ASCII.
TEST(Onnx, FileStringsArePrintable) {
  const Model m = small_model(4, 7);
  onnx::ModelProto p;
  ASSERT_TRUE(p.ParseFromString(pdma::interop::export_onnx_bytes(m)));
  p.set_producer_name("caf\xc3 \x99\n");
  std::string bytes;
  ASSERT_TRUE(p.SerializeToString(&bytes));
  pdma::interop::OnnxImportReport rep;
  const Model back = pdma::interop::import_onnx_bytes(bytes, "<mem>", {}, &rep);
  EXPECT_EQ(rep.producer.rfind("caf\\xc3 \\x99\\x0a", 0), 0u) << rep.producer;
  EXPECT_FALSE(pdma::infer::model_hash(pdma::infer::model_to_json(back)).empty());  // the JSON text is valid
  p.mutable_graph()->mutable_node(3)->set_op_type("Bad\nOp");
  p.SerializeToString(&bytes);
  try {
    (void)pdma::interop::import_onnx_bytes(bytes, "F.onnx");
    FAIL() << "accepted an unknown operator";
  } catch (const pdma::InputError& e) {
    EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("(Bad\\x0aOp): unsupported operator"), std::string::npos) << e.what();
  }
}

TEST(Onnx, Refusals) {
  const auto expect_refusal = [](const std::string& bytes, const std::string& part) {
    try {
      (void)pdma::interop::import_onnx_bytes(bytes, "F.onnx");
      ADD_FAILURE() << "accepted; expected: " << part;
    } catch (const pdma::InputError& e) {
      const std::string msg = e.what();
      EXPECT_EQ(msg.rfind("F.onnx: ", 0), 0u) << msg;
      EXPECT_NE(msg.find(part), std::string::npos) << msg;
      EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
    }
  };
  expect_refusal("", "an empty file");
  expect_refusal("\xff\xff\xff garbage", "not an ONNX model");
  const Model m = small_model(4, 6);
  const std::string good = pdma::interop::export_onnx_bytes(m);
  expect_refusal(good.substr(0, good.size() / 2), "not an ONNX model");
  onnx::ModelProto p;
  ASSERT_TRUE(p.ParseFromString(good));
  p.mutable_graph()->mutable_node(3)->set_op_type("LeakyRelu");
  std::string bytes;
  p.SerializeToString(&bytes);
  expect_refusal(bytes, "node 3 'layer0.out' (LeakyRelu): unsupported operator");
  pdma::interop::OnnxImportOptions opt;
  opt.test_vectors = 0;
  EXPECT_THROW((void)pdma::interop::import_onnx_bytes(good, "<mem>", opt), pdma::InputError);
  EXPECT_THROW((void)pdma::interop::import_onnx(std::filesystem::path(PDMA_TEST_TMP) / "none.onnx"), pdma::InputError);
}

}  // namespace
