#!/usr/bin/python3
"""Writes the ONNX part of the malformed-input corpus (tests/data/bad/onnx/) and the fuzz seeds of fuzz_onnx
(tests/fuzz/corpus/fuzz_onnx/): /usr/bin/python3 tests/data/bad/make_onnx.py  (needs python3-onnx, numpy).
Every file is a small variation of one valid MLP for N = 4 (10 inputs -> 6 -> 4)."""
import pathlib

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

ROOT = pathlib.Path(__file__).resolve().parents[3]
BAD = ROOT / "tests" / "data" / "bad" / "onnx"
SEEDS = ROOT / "tests" / "fuzz" / "corpus" / "fuzz_onnx"
RNG = np.random.default_rng(7)


def mlp(d=10, hidden=6, n=4, last_act="Sigmoid", w0=None, act0="Relu", extra_nodes=(), inputs=None, trans_a=0,
        second_in=None, init_override=None):
    w0 = RNG.normal(size=(hidden, d)).astype(np.float32) if w0 is None else w0
    w1 = RNG.normal(size=(n, second_in or hidden)).astype(np.float32)
    inits = [numpy_helper.from_array(np.zeros(d, np.float32), "mean"),
             numpy_helper.from_array(np.ones(d, np.float32), "std"),
             numpy_helper.from_array(w0, "w0"), numpy_helper.from_array(np.zeros(hidden, np.float32), "b0"),
             numpy_helper.from_array(w1, "w1"), numpy_helper.from_array(np.zeros(n, np.float32), "b1")]
    if init_override:
        inits = [init_override.get(t.name, t) for t in inits]
    nodes = [helper.make_node("Sub", ["x", "mean"], ["c"]), helper.make_node("Div", ["c", "std"], ["s"]),
             helper.make_node("Gemm", ["s", "w0", "b0"], ["h0"], transB=1, transA=trans_a),
             helper.make_node(act0, ["h0"], ["a0"]),
             helper.make_node("Gemm", ["a0", "w1", "b1"], ["h1"], transB=1),
             helper.make_node(last_act, ["h1"], ["y"])] + list(extra_nodes)
    g = helper.make_graph(nodes, "mlp", inputs or [helper.make_tensor_value_info("x", TensorProto.FLOAT, ["batch", d])],
                          [helper.make_tensor_value_info(nodes[-1].output[0], TensorProto.FLOAT, ["batch", n])], inits)
    return helper.make_model(g, producer_name="pdma-corpus", opset_imports=[helper.make_opsetid("", 13)])


def save(path, model_or_bytes):
    data = model_or_bytes if isinstance(model_or_bytes, bytes) else model_or_bytes.SerializeToString()
    path.write_bytes(data)


def main():
    BAD.mkdir(parents=True, exist_ok=True)
    SEEDS.mkdir(parents=True, exist_ok=True)
    valid = mlp()
    onnx.checker.check_model(valid)
    save(SEEDS / "valid.onnx", valid)
    save(SEEDS / "logits.onnx", mlp(last_act="Identity"))
    save(BAD / "empty.onnx", b"")
    save(BAD / "not_onnx.onnx", b"\xff\xff\xff\xff this is not an ONNX file\n")
    save(BAD / "truncated.onnx", valid.SerializeToString()[:200])
    save(BAD / "softmax_output.onnx", mlp(last_act="Softmax"))
    save(BAD / "relu_output.onnx", mlp(last_act="Relu"))
    save(BAD / "wrong_input_size.onnx", mlp(d=12))
    save(BAD / "layers_not_chained.onnx", mlp(second_in=5))
    save(BAD / "gemm_trans_a.onnx", mlp(trans_a=1))
    w = RNG.normal(size=(6, 10)).astype(np.float32)
    w[2, 3] = np.nan
    save(BAD / "nan_weight.onnx", mlp(w0=w))
    save(BAD / "int64_weight.onnx",
         mlp(init_override={"w0": numpy_helper.from_array(np.ones((6, 10), np.int64), "w0")}))
    short = numpy_helper.from_array(np.ones((6, 10), np.float32), "w0")
    short.raw_data = short.raw_data[:-4]
    save(BAD / "raw_data_short.onnx", mlp(init_override={"w0": short}))
    ext = numpy_helper.from_array(np.ones((6, 10), np.float32), "w0")
    ext.ClearField("raw_data")
    ext.data_location = TensorProto.EXTERNAL
    ext.external_data.add(key="location", value="weights.bin")
    save(BAD / "external_data.onnx", mlp(init_override={"w0": ext}))
    save(BAD / "two_inputs.onnx", mlp(inputs=[helper.make_tensor_value_info("x", TensorProto.FLOAT, ["batch", 10]),
                                              helper.make_tensor_value_info("z", TensorProto.FLOAT, ["batch", 10])]))
    conv = mlp()
    conv.graph.node[3].op_type = "Conv"
    save(BAD / "conv.onnx", conv)
    branch = mlp()
    branch.graph.node[4].input[1] = "s"  # a second data path into the output layer
    save(BAD / "branch.onnx", branch)
    dtype = mlp(inputs=[helper.make_tensor_value_info("x", TensorProto.DOUBLE, ["batch", 10])])
    save(BAD / "input_float64.onnx", dtype)


if __name__ == "__main__":
    main()
