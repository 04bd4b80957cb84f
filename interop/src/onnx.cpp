// ONNX <-> pinning MLP through ONNX's generated protobuf classes (onnx/onnx_pb.h). See onnx.hpp for the subset.
#include "pdma/interop/onnx.hpp"

#include <onnx/onnx_pb.h>

#include <bit>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>
#include <system_error>
#include <utility>

#include <nlohmann/json.hpp>

#include "pdma/core/error.hpp"
#include "pdma/core/sha256.hpp"
#include "pdma/core/version.hpp"
#include "pdma/pinning/graph.hpp"
#include "pdma/pinning/random.hpp"
#include "pdma/pinning/topology.hpp"

namespace pdma::interop {
namespace {

using infer::Activation;
using infer::DenseLayer;

// Largest tensor accepted (elements): far above any pinning MLP, low enough that a hostile file cannot exhaust memory.
constexpr std::int64_t kMaxTensorElements = std::int64_t{1} << 26;
constexpr std::int64_t kExportOpset = 13;
constexpr std::int64_t kExportIrVersion = 8;

/// A string from the file as printable ASCII (other bytes as \xNN): keeps messages on one line and JSON valid.
std::string printable(std::string_view text) {
  std::string out;
  for (const char ch : text) {
    const auto c = static_cast<unsigned char>(ch);
    if (c >= 0x20 && c < 0x7f) {
      out += ch;
    } else {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02x", c);
      out += buf;
    }
  }
  return out;
}

[[noreturn]] void fail(std::string_view source, const std::string& msg) {
  throw InputError(std::string(source) + ": " + msg);
}

// A constant: its dims and its values widened to double.
struct Tensor {
  std::vector<std::int64_t> dims;
  std::vector<double> v;
};

std::uint32_t le32(const unsigned char* p) {
  return std::uint32_t{p[0]} | std::uint32_t{p[1]} << 8 | std::uint32_t{p[2]} << 16 | std::uint32_t{p[3]} << 24;
}
std::uint64_t le64(const unsigned char* p) { return std::uint64_t{le32(p)} | std::uint64_t{le32(p + 4)} << 32; }

Tensor read_tensor(const onnx::TensorProto& t, std::string_view src) {
  const std::string what = "tensor '" + printable(t.name()) + "'";
  if (t.data_location() == onnx::TensorProto::EXTERNAL || t.external_data_size() > 0)
    fail(src, what + ": external data is not supported (save the model with its weights inside the file)");
  Tensor out;
  std::int64_t count = 1;
  for (std::int64_t d : t.dims()) {
    if (d < 0 || d > kMaxTensorElements) fail(src, what + ": dimension " + std::to_string(d) + " out of range");
    count *= d;
    if (count > kMaxTensorElements) fail(src, what + ": more than " + std::to_string(kMaxTensorElements) + " elements");
    out.dims.push_back(d);
  }
  const auto n = static_cast<std::size_t>(count);
  const std::string& raw = t.raw_data();
  const auto* bytes = reinterpret_cast<const unsigned char*>(raw.data());
  if (t.data_type() == onnx::TensorProto::FLOAT) {
    if (!raw.empty()) {
      if (raw.size() != 4 * n)
        fail(src, what + ": raw_data holds " + std::to_string(raw.size()) + " bytes, expected " + std::to_string(4 * n));
      out.v.resize(n);
      for (std::size_t i = 0; i < n; ++i) out.v[i] = std::bit_cast<float>(le32(bytes + 4 * i));
    } else {
      if (static_cast<std::size_t>(t.float_data_size()) != n)
        fail(src, what + ": float_data holds " + std::to_string(t.float_data_size()) + " values, expected " +
                      std::to_string(n));
      out.v.assign(t.float_data().begin(), t.float_data().end());
    }
  } else if (t.data_type() == onnx::TensorProto::DOUBLE) {
    if (!raw.empty()) {
      if (raw.size() != 8 * n)
        fail(src, what + ": raw_data holds " + std::to_string(raw.size()) + " bytes, expected " + std::to_string(8 * n));
      out.v.resize(n);
      for (std::size_t i = 0; i < n; ++i) out.v[i] = std::bit_cast<double>(le64(bytes + 8 * i));
    } else {
      if (static_cast<std::size_t>(t.double_data_size()) != n)
        fail(src, what + ": double_data holds " + std::to_string(t.double_data_size()) + " values, expected " +
                      std::to_string(n));
      out.v.assign(t.double_data().begin(), t.double_data().end());
    }
  } else {
    fail(src, what + ": element type " + std::to_string(t.data_type()) + ", expected float32 (1) or float64 (11)");
  }
  for (std::size_t i = 0; i < n; ++i)
    if (!std::isfinite(out.v[i]) || std::abs(out.v[i]) > std::numeric_limits<float>::max())
      fail(src, what + ": entry " + std::to_string(i) + " is not a finite float32");
  return out;
}

const onnx::AttributeProto* find_attr(const onnx::NodeProto& nd, std::string_view name) {
  for (const auto& a : nd.attribute())
    if (a.name() == name) return &a;
  return nullptr;
}

std::string fmt_shape(const std::vector<std::int64_t>& dims) {
  std::string s = "[";
  for (std::size_t i = 0; i < dims.size(); ++i) s += (i ? ", " : "") + std::to_string(dims[i]);
  return s + "]";
}

std::optional<double> parse_number(const std::string& text) {
  double v = 0;
  const auto [p, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc() || p != text.data() + text.size() || !std::isfinite(v)) return std::nullopt;
  return v;
}

std::string number_text(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

// The layers, the standardisation and what the walk saw.
struct Parsed {
  std::vector<DenseLayer> layers;
  std::optional<std::vector<double>> mean, std;  // size 1 (broadcast) or D
  std::int64_t declared_input = 0;               // last dimension of the graph input, 0 when symbolic
  bool last_activation_set = false;
};

Parsed walk_graph(const onnx::GraphProto& graph, std::string_view src, OnnxImportReport& rep) {
  std::map<std::string, Tensor> consts;
  for (const auto& init : graph.initializer()) consts[init.name()] = read_tensor(init, src);
  if (graph.sparse_initializer_size() > 0) fail(src, "sparse initializers are not supported");

  std::vector<const onnx::ValueInfoProto*> data_inputs;
  for (const auto& in : graph.input())
    if (!consts.count(in.name())) data_inputs.push_back(&in);
  if (data_inputs.size() != 1)
    fail(src, "graph has " + std::to_string(data_inputs.size()) +
                  " inputs that are not initializers, expected 1 (the vectorised Laplacian)");
  if (graph.output_size() != 1)
    fail(src, "graph has " + std::to_string(graph.output_size()) + " outputs, expected 1 (the N pin scores)");
  Parsed p;
  const auto& in = *data_inputs[0];
  if (in.type().has_tensor_type()) {
    const auto& tt = in.type().tensor_type();
    if (tt.elem_type() != onnx::TensorProto::FLOAT)
      fail(src, "input '" + printable(in.name()) + "': element type " + std::to_string(tt.elem_type()) +
                    ", expected float32 (1)");
    if (tt.has_shape()) {
      const int rank = tt.shape().dim_size();
      if (rank != 1 && rank != 2)
        fail(src, "input '" + printable(in.name()) + "': rank " + std::to_string(rank) + ", expected [batch, N(N+1)/2]");
      const auto& last = tt.shape().dim(rank - 1);
      if (last.has_dim_value()) p.declared_input = last.dim_value();
    }
  }

  std::string cur = in.name();
  bool act_set = false;    // the open layer has its activation
  bool bias_open = false;  // the open layer came from MatMul/Gemm and has no activation yet: an Add may follow
  for (int i = 0; i < graph.node_size(); ++i) {
    const auto& nd = graph.node(i);
    const std::string& op = nd.op_type();
    const std::string where = "node " + std::to_string(i) + (nd.name().empty() ? "" : " '" + printable(nd.name()) + "'") +
                              " (" + printable(op) + ")";
    if (!nd.domain().empty() && nd.domain() != "ai.onnx")
      fail(src, where + ": operator domain '" + printable(nd.domain()) + "' is not supported (only the default ONNX domain)");
    rep.ops.push_back(printable(op));
    if (op == "Constant") {
      const onnx::AttributeProto* v = find_attr(nd, "value");
      if (nd.output_size() != 1 || !v || !v->has_t())
        fail(src, where + ": expected a 'value' tensor attribute and one output");
      consts[nd.output(0)] = read_tensor(v->t(), src);
      continue;
    }
    int data_idx = -1;
    for (int k = 0; k < nd.input_size(); ++k) {
      const std::string& name = nd.input(k);
      if (name == cur && data_idx < 0) data_idx = k;
      else if (!name.empty() && !consts.count(name))
        fail(src, where + ": input '" + printable(name) + "' is neither the previous node's output nor a constant "
                          "(only a chain of layers is supported)");
    }
    if (data_idx < 0)
      fail(src, where + ": does not read the previous node's output '" + printable(cur) + "' (only a chain of layers is supported)");
    if (nd.output_size() < 1) fail(src, where + ": no output");
    auto const_input = [&](int k) -> const Tensor& {
      if (k >= nd.input_size() || nd.input(k).empty()) fail(src, where + ": missing input " + std::to_string(k));
      return consts.at(nd.input(k));
    };

    if (op == "Identity" || op == "Dropout") {
      if (op == "Dropout" && nd.output_size() > 1 && !nd.output(1).empty())
        fail(src, where + ": a Dropout mask output is not supported");
    } else if (op == "Flatten") {
      const onnx::AttributeProto* axis = find_attr(nd, "axis");
      if (axis && axis->i() != 1) fail(src, where + ": axis " + std::to_string(axis->i()) + ", expected 1");
    } else if (op == "Sub" || op == "Div") {
      if (!p.layers.empty())
        fail(src, where + ": only the input standardisation (Sub then Div before the first layer) is supported");
      if (data_idx != 0) fail(src, where + ": expected (input " + op + " constant)");
      const Tensor& c = const_input(1);
      if (op == "Sub") {
        if (p.mean || p.std) fail(src, where + ": a second Sub, or Sub after Div (expected (x - mean) / std)");
        p.mean = c.v;
      } else {
        if (p.std) fail(src, where + ": a second Div");
        for (std::size_t k = 0; k < c.v.size(); ++k)
          if (!(c.v[k] > 0))
            fail(src, where + ": divisor entry " + std::to_string(k) + " is " + number_text(c.v[k]) + ", expected > 0");
        p.std = c.v;
      }
      if (c.v.empty()) fail(src, where + ": an empty constant");
      rep.standardisation_in_graph = true;
    } else if (op == "Gemm" || op == "MatMul") {
      if (data_idx != 0) fail(src, where + ": the data must be the first input");
      const Tensor& w = const_input(1);
      if (w.dims.size() != 2) fail(src, where + ": weight of shape " + fmt_shape(w.dims) + ", expected a matrix");
      bool trans_b = false;
      if (op == "Gemm") {
        const auto* ta = find_attr(nd, "transA");
        const auto* tb = find_attr(nd, "transB");
        const auto* alpha = find_attr(nd, "alpha");
        const auto* beta = find_attr(nd, "beta");
        if (ta && ta->i() != 0) fail(src, where + ": transA = " + std::to_string(ta->i()) + ", expected 0");
        if (alpha && alpha->f() != 1.0f) fail(src, where + ": alpha = " + number_text(alpha->f()) + ", expected 1");
        if (beta && beta->f() != 1.0f) fail(src, where + ": beta = " + number_text(beta->f()) + ", expected 1");
        trans_b = tb && tb->i() != 0;
      }
      DenseLayer l;
      l.in = static_cast<int>(trans_b ? w.dims[1] : w.dims[0]);
      l.out = static_cast<int>(trans_b ? w.dims[0] : w.dims[1]);
      if (l.in < 1 || l.out < 1) fail(src, where + ": weight of shape " + fmt_shape(w.dims));
      l.activation = Activation::linear;
      l.weight.resize(static_cast<std::size_t>(l.in) * static_cast<std::size_t>(l.out));
      for (int o = 0; o < l.out; ++o)
        for (int k = 0; k < l.in; ++k)
          l.weight[static_cast<std::size_t>(o) * l.in + k] = static_cast<float>(
              trans_b ? w.v[static_cast<std::size_t>(o) * l.in + k] : w.v[static_cast<std::size_t>(k) * l.out + o]);
      l.bias.assign(static_cast<std::size_t>(l.out), 0.0f);
      if (op == "Gemm" && nd.input_size() > 2 && !nd.input(2).empty()) {
        const Tensor& b = const_input(2);
        if (b.v.size() != static_cast<std::size_t>(l.out) && b.v.size() != 1)
          fail(src, where + ": bias of shape " + fmt_shape(b.dims) + ", expected " + std::to_string(l.out) + " values");
        for (int o = 0; o < l.out; ++o) l.bias[static_cast<std::size_t>(o)] = static_cast<float>(b.v[b.v.size() == 1 ? 0 : o]);
      }
      if (!p.layers.empty() && p.layers.back().out != l.in)
        fail(src, where + ": takes " + std::to_string(l.in) + " inputs, the previous layer has " +
                      std::to_string(p.layers.back().out) + " outputs");
      p.layers.push_back(std::move(l));
      act_set = false;
      bias_open = true;
    } else if (op == "Add") {
      if (p.layers.empty() || !bias_open)
        fail(src, where + ": an Add is supported only as the bias right after MatMul or Gemm");
      const Tensor& b = const_input(data_idx == 0 ? 1 : 0);
      DenseLayer& l = p.layers.back();
      if (b.v.size() != static_cast<std::size_t>(l.out) && b.v.size() != 1)
        fail(src, where + ": bias of shape " + fmt_shape(b.dims) + ", expected " + std::to_string(l.out) + " values");
      for (int o = 0; o < l.out; ++o)
        l.bias[static_cast<std::size_t>(o)] += static_cast<float>(b.v[b.v.size() == 1 ? 0 : o]);
      bias_open = false;
    } else if (op == "Relu" || op == "Sigmoid" || op == "Tanh") {
      if (p.layers.empty()) fail(src, where + ": an activation before the first layer");
      if (act_set) fail(src, where + ": a second activation on one layer");
      p.layers.back().activation = op == "Relu" ? Activation::relu : op == "Sigmoid" ? Activation::sigmoid : Activation::tanh;
      act_set = true;
      bias_open = false;
    } else {
      fail(src, where + ": unsupported operator (supported: Gemm, MatMul, Add, Relu, Sigmoid, Tanh, Sub, Div, "
                        "Identity, Flatten, Dropout, Constant)");
    }
    cur = nd.output(0);
  }
  if (graph.output(0).name() != cur)
    fail(src, "graph output '" + printable(graph.output(0).name()) + "' is not the last node's output '" + printable(cur) +
                  "'");
  if (p.layers.empty()) fail(src, "no dense layer (Gemm or MatMul) in the graph");
  p.last_activation_set = act_set;
  return p;
}

std::vector<float> expand(const std::vector<double>& v, int d, std::string_view src, const char* what) {
  if (v.size() != 1 && v.size() != static_cast<std::size_t>(d))
    fail(src, std::string(what) + ": " + std::to_string(v.size()) + " values, expected " + std::to_string(d) +
                  " (the first layer's inputs) or 1");
  std::vector<float> out(static_cast<std::size_t>(d));
  for (int i = 0; i < d; ++i) out[static_cast<std::size_t>(i)] = static_cast<float>(v[v.size() == 1 ? 0 : i]);
  return out;
}

}  // namespace

infer::Model import_onnx_bytes(std::string_view bytes, std::string_view source, const OnnxImportOptions& options,
                               OnnxImportReport* report) {
  if (options.test_vectors < 1 || options.test_vectors > 1000)
    throw InputError("test_vectors = " + std::to_string(options.test_vectors) + ": expected 1..1000");
  if (bytes.empty()) fail(source, "an empty file (expected an ONNX model)");
  if (bytes.size() > static_cast<std::size_t>(std::numeric_limits<int>::max())) fail(source, "larger than 2 GiB");
  onnx::ModelProto m;
  if (!m.ParseFromArray(bytes.data(), static_cast<int>(bytes.size())))
    fail(source, "not an ONNX model (the protobuf message does not parse; truncated or another format?)");
  if (!m.has_graph()) fail(source, "not an ONNX model (no graph)");
  OnnxImportReport rep;
  rep.producer = printable(m.producer_name() + (m.producer_version().empty() ? "" : " " + m.producer_version()));
  for (const auto& os : m.opset_import())
    if (os.domain().empty() || os.domain() == "ai.onnx") rep.opset = os.version();
  rep.file_sha256 = sha256_hex(bytes);

  Parsed p = walk_graph(m.graph(), source, rep);
  const int d = p.layers.front().in;
  const int n = p.layers.back().out;
  if (p.declared_input > 0 && p.declared_input != d)
    fail(source, "input has " + std::to_string(p.declared_input) + " columns, the first layer takes " + std::to_string(d));
  if (pinning::laplacian_vector_size(n) != d)
    fail(source, "the network maps " + std::to_string(d) + " inputs to " + std::to_string(n) +
                     " outputs; a pinning MLP for N = " + std::to_string(n) + " agents takes N(N+1)/2 = " +
                     std::to_string(pinning::laplacian_vector_size(n)) + " (the vectorised Laplacian)");
  DenseLayer& last = p.layers.back();
  if (!p.last_activation_set) {
    last.activation = Activation::sigmoid;  // logits in the file: the model's scores are their sigmoid
    rep.sigmoid_added = true;
  } else if (last.activation != Activation::sigmoid) {
    fail(source, "the last layer ends in " + std::string(infer::to_string(last.activation)) +
                     ", expected Sigmoid or no activation (logits)");
  }

  if ((options.mean || options.std) && rep.standardisation_in_graph)
    fail(source, "the graph standardises its input (Sub/Div nodes) and a standardisation was given too");
  std::vector<float> mean(static_cast<std::size_t>(d), 0.0f), stdv(static_cast<std::size_t>(d), 1.0f);
  if (p.mean) mean = expand(*p.mean, d, source, "Sub constant");
  if (p.std) stdv = expand(*p.std, d, source, "Div constant");
  if (options.mean) {
    if (options.mean->size() != static_cast<std::size_t>(d))
      throw InputError("mean: " + std::to_string(options.mean->size()) + " values, expected " + std::to_string(d));
    mean = *options.mean;
  }
  if (options.std) {
    if (options.std->size() != static_cast<std::size_t>(d))
      throw InputError("std: " + std::to_string(options.std->size()) + " values, expected " + std::to_string(d));
    stdv = *options.std;
  }

  // Gains and threshold: the options, else pdma's own metadata (written by export), else the paper's defaults.
  std::map<std::string, std::string> meta;
  for (const auto& kv : m.metadata_props()) meta[kv.key()] = kv.value();
  auto meta_number = [&](const char* key) -> std::optional<double> {
    const auto it = meta.find(key);
    if (it == meta.end()) return std::nullopt;
    const auto v = parse_number(it->second);
    if (!v) fail(source, std::string("metadata '") + key + "': '" + printable(it->second) + "' is not a finite number");
    return v;
  };
  pinning::RateParams decision;
  if (options.decision) {
    decision = *options.decision;
  } else {
    const auto gc = meta_number("pdma.control_gain"), c = meta_number("pdma.pinning_gain"), rho = meta_number("pdma.rho_star");
    try {
      decision = pinning::RateParams(gc.value_or(30.0), c.value_or(1.0), rho.value_or(10.0));
    } catch (const std::invalid_argument& e) {
      fail(source, std::string("metadata: ") + e.what());
    }
  }
  float threshold = 0.5f;
  if (options.threshold) threshold = *options.threshold;
  else if (const auto t = meta_number("pdma.threshold")) threshold = static_cast<float>(*t);

  nlohmann::json training = {{"imported_from", {{"format", "onnx"},
                                                {"file", printable(source)},
                                                {"sha256", rep.file_sha256},
                                                {"producer", rep.producer},
                                                {"opset", rep.opset},
                                                {"sigmoid_added", rep.sigmoid_added}}}};
  auto build = [&](std::vector<infer::TestVector> tv) {
    try {
      return infer::Model(n, mean, stdv, p.layers, decision, threshold, training, std::move(tv));
    } catch (const std::invalid_argument& e) {
      fail(source, e.what());
    }
  };
  const infer::Model plain = build({});
  // Test vectors: seeded Erdos-Renyi graphs (p = 0.4), scored by pdma's forward pass.
  std::vector<infer::TestVector> tvs;
  std::vector<float> scratch(plain.scratch_size());
  for (int t = 0; t < options.test_vectors; ++t) {
    pinning::Rng rng(pinning::derive_seed(options.seed, {0x6f6e6e78ULL, static_cast<std::uint64_t>(t)}));
    const pinning::Graph g = pinning::erdos_renyi(n, 0.4, rng);
    infer::TestVector tv;
    tv.input.resize(static_cast<std::size_t>(d));
    pinning::vectorize_laplacian(g, tv.input.data());
    tv.output.resize(static_cast<std::size_t>(n));
    plain.forward(tv.input.data(), tv.output.data(), scratch.data());
    tvs.push_back(std::move(tv));
  }
  if (report) *report = rep;
  return build(std::move(tvs));
}

infer::Model import_onnx(const std::filesystem::path& path, const OnnxImportOptions& options, OnnxImportReport* report) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw InputError(path.string() + ": no such file");
  if (std::filesystem::is_directory(path, ec)) throw InputError(path.string() + ": is a directory, not an ONNX file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path.string() + ": cannot be opened");
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return import_onnx_bytes(bytes, path.string(), options, report);
}

namespace {

void set_tensor(onnx::TensorProto* t, const std::string& name, std::vector<std::int64_t> dims, const std::vector<float>& v) {
  t->set_name(name);
  t->set_data_type(onnx::TensorProto::FLOAT);
  for (std::int64_t d : dims) t->add_dims(d);
  std::string raw(4 * v.size(), '\0');
  for (std::size_t i = 0; i < v.size(); ++i) {
    const auto u = std::bit_cast<std::uint32_t>(v[i]);
    for (int b = 0; b < 4; ++b) raw[4 * i + static_cast<std::size_t>(b)] = static_cast<char>((u >> (8 * b)) & 0xffu);
  }
  t->set_raw_data(std::move(raw));
}

void set_value_info(onnx::ValueInfoProto* vi, const std::string& name, std::int64_t width) {
  vi->set_name(name);
  auto* tt = vi->mutable_type()->mutable_tensor_type();
  tt->set_elem_type(onnx::TensorProto::FLOAT);
  tt->mutable_shape()->add_dim()->set_dim_param("batch");
  tt->mutable_shape()->add_dim()->set_dim_value(width);
}

onnx::NodeProto* add_node(onnx::GraphProto* g, const std::string& op, std::vector<std::string> in, const std::string& out) {
  auto* nd = g->add_node();
  nd->set_op_type(op);
  nd->set_name(out);
  for (auto& s : in) nd->add_input(std::move(s));
  nd->add_output(out);
  return nd;
}

}  // namespace

std::string export_onnx_bytes(const infer::Model& model) {
  onnx::ModelProto m;
  m.set_ir_version(kExportIrVersion);
  m.set_producer_name("pdma");
  m.set_producer_version(kVersion);
  m.set_doc_string("pdma pinning MLP: vectorised Laplacian (upper triangle row-major) -> N pin scores (eq. 30, 33-34)");
  auto* os = m.add_opset_import();
  os->set_domain("");
  os->set_version(kExportOpset);
  const nlohmann::json doc = infer::model_to_json(model);
  const std::pair<const char*, std::string> props[] = {
      {"pdma.format", std::string(infer::kModelFormat)},
      {"pdma.sha256", doc.value("sha256", std::string())},
      {"pdma.n_agents", std::to_string(model.n_agents())},
      {"pdma.control_gain", number_text(model.decision().control_gain)},
      {"pdma.pinning_gain", number_text(model.decision().pinning_gain)},
      {"pdma.rho_star", number_text(model.decision().rho_star)},
      {"pdma.threshold", number_text(static_cast<double>(model.threshold()))},
  };
  for (const auto& [k, v] : props) {
    auto* e = m.add_metadata_props();
    e->set_key(k);
    e->set_value(v);
  }
  auto* g = m.mutable_graph();
  g->set_name("pdma_pinning_mlp");
  const int d = model.input_size();
  set_value_info(g->add_input(), "laplacian", d);
  set_tensor(g->add_initializer(), "mean", {d}, model.mean());
  set_tensor(g->add_initializer(), "std", {d}, model.std());
  add_node(g, "Sub", {"laplacian", "mean"}, "centred");
  add_node(g, "Div", {"centred", "std"}, "standardised");
  std::string cur = "standardised";
  const auto& layers = model.layers();
  for (std::size_t i = 0; i < layers.size(); ++i) {
    const DenseLayer& l = layers[i];
    const std::string w = "layer" + std::to_string(i) + ".weight", b = "layer" + std::to_string(i) + ".bias";
    set_tensor(g->add_initializer(), w, {l.out, l.in}, l.weight);
    set_tensor(g->add_initializer(), b, {l.out}, l.bias);
    const bool last = i + 1 == layers.size();
    const bool has_act = l.activation != Activation::linear;
    const std::string gemm_out = last && !has_act ? "scores" : "layer" + std::to_string(i) + ".linear";
    auto* gemm = add_node(g, "Gemm", {cur, w, b}, gemm_out);
    auto* tb = gemm->add_attribute();
    tb->set_name("transB");
    tb->set_type(onnx::AttributeProto::INT);
    tb->set_i(1);
    cur = gemm_out;
    if (has_act) {
      const std::string out = last ? "scores" : "layer" + std::to_string(i) + ".out";
      const char* op = l.activation == Activation::relu ? "Relu" : l.activation == Activation::sigmoid ? "Sigmoid" : "Tanh";
      add_node(g, op, {cur}, out);
      cur = out;
    }
  }
  set_value_info(g->add_output(), "scores", model.n_agents());
  std::string out;
  if (!m.SerializeToString(&out)) throw std::runtime_error("ONNX export: the protobuf message does not serialize");
  return out;
}

void export_onnx(const infer::Model& model, const std::filesystem::path& path) {
  const std::string bytes = export_onnx_bytes(model);
  const std::filesystem::path tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw InputError(path.string() + ": cannot be opened for writing");
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    if (!out.flush()) throw InputError(path.string() + ": write failed");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) throw InputError(path.string() + ": cannot be written (" + ec.message() + ")");
}

}  // namespace pdma::interop
