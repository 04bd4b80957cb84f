// ONNX import and export of the pinning MLP (pdma::infer::Model, docs/formats.md "Model file"; docs/python.md).
// Import reads feed-forward MLPs: one float input [B, N(N+1)/2] (the raw vectorised Laplacian), an optional input
// standardisation as Sub (mean) then Div (std) nodes, dense layers as Gemm (transA = 0, alpha = beta = 1, W in
// either orientation) or MatMul + Add, each followed by at most one of Relu, Tanh, Sigmoid; the last layer has N
// outputs and a Sigmoid or no activation (then the network's outputs are logits and the imported model applies the
// sigmoid: its scores are sigmoid(outputs)). Anything else is refused with one pdma::InputError naming the file,
// the node and what was expected. The result is a self-verifying model: its test vectors are computed by pdma.
// Export writes the same structure (Sub, Div, Gemm with transB = 1, activations; opset 13) plus metadata_props with
// the gains, the threshold and the model's sha256, which import reads back.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "pdma/infer/model.hpp"
#include "pdma/pinning/rate.hpp"

namespace pdma::interop {

/// Settings of an import (validated by import_onnx; InputError names the field).
struct OnnxImportOptions {
  /// Input standardisation given outside the graph (input_size values each, std > 0). Refused when the graph has
  /// Sub/Div nodes too. Neither: mean 0, std 1.
  std::optional<std::vector<float>> mean, std;
  /// Gains the decisions are certified against; unset: the file's pdma metadata, else Gc = 30, C = 1, rho* = 10.
  std::optional<pinning::RateParams> decision;
  /// Decoder threshold; unset: the file's pdma metadata, else 0.5.
  std::optional<float> threshold;
  /// Test vectors written into the model (computed by pdma's forward pass on seeded random graphs), 1..1000.
  int test_vectors = 8;
  std::uint64_t seed = 1;  ///< seed of the test vectors' graphs
};

/// What an import found (for the CLI's one-line summary).
struct OnnxImportReport {
  std::string producer;          ///< producer_name and producer_version of the file
  std::int64_t opset = 0;        ///< default-domain opset version
  std::vector<std::string> ops;  ///< op_type of every node, in order
  bool standardisation_in_graph = false;
  bool sigmoid_added = false;    ///< the last layer had no Sigmoid: its outputs were read as logits
  std::string file_sha256;       ///< SHA-256 (hex) of the ONNX file's bytes
};

/// Reads an ONNX file and returns the equivalent self-verifying pdma model. InputError "FILE: ..." on a file that
/// is not ONNX, an unsupported operator or structure, a non-float or non-finite tensor, or shapes that do not chain.
infer::Model import_onnx(const std::filesystem::path& path, const OnnxImportOptions& options = {},
                         OnnxImportReport* report = nullptr);
/// Same from the file's bytes; `source` names it in messages.
infer::Model import_onnx_bytes(std::string_view bytes, std::string_view source, const OnnxImportOptions& options = {},
                               OnnxImportReport* report = nullptr);

/// The model as a serialized ONNX ModelProto (opset 13; input "laplacian" [batch, N(N+1)/2], output "scores").
std::string export_onnx_bytes(const infer::Model& model);
/// Writes export_onnx_bytes() to `path` atomically (temp file + rename); InputError when it cannot be written.
void export_onnx(const infer::Model& model, const std::filesystem::path& path);

}  // namespace pdma::interop
