"""The decoder step as a hand-built ONNX graph: the same math as `model.DecoderStep`, fewer kernels.

Served greedy decoding calls this graph once per step (~n calls per route), and at one
rollout each call costs ~2 us per kernel, whatever the kernel does. The tracing exporter
spends a third of its kernels on shape arithmetic (Shape, Gather, Concat for every
reshape and expand); here reshapes copy dimensions with 0, the last node's embedding is
one GatherND (batch_dims=1), and the mask becomes one additive bias used twice, which
cuts the step from 35 kernels (after onnxruntime's fusions) to 26 and ~20 us per call.
Inputs, outputs and dynamic axes are those of `export.DECODER_INPUTS/OUTPUTS`;
`tests/test_trainer.py` checks the log-probs against the torch module.
"""

from __future__ import annotations

import math

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

from model_export.model import DecoderStep


def decoder_step_graph(decoder: DecoderStep, opset: int) -> onnx.ModelProto:
    """An ONNX model computing `decoder(...)` (log-probs, -inf where the mask is False)."""
    cfg = decoder.cfg
    d, heads = cfg.embed_dim, cfg.n_heads
    dk = d // heads
    w_step = decoder.project_step.weight.detach().cpu().numpy().astype(np.float32)  # (d, d + 2)
    w_out = decoder.project_out.weight.detach().cpu().numpy().astype(np.float32)  # (d, d)
    consts = {
        "w_step_t": w_step.T.copy(),  # (d + 2, d): step features -> query
        "w_out_t": w_out.T.copy(),
        "heads_shape": np.array([0, 0, heads, dk], np.int64),
        "model_shape": np.array([0, 0, d], np.int64),
        "column_shape": np.array([-1, 1], np.int64),
        "axis_last": np.array([-1], np.int64),
        "axis_1": np.array([1], np.int64),
        "zero": np.array(0.0, np.float32),
        "minus_inf": np.array(-np.inf, np.float32),
        "glimpse_scale": np.array(1.0 / math.sqrt(dk), np.float32),
        "logit_scale": np.array(1.0 / math.sqrt(d), np.float32),
        "tanh_clip": np.array(cfg.tanh_clip, np.float32),
    }
    node = helper.make_node
    nodes = [
        # query = graph_context + W_step [h_last, remaining / range_norm, remaining]
        node("Unsqueeze", ["last_node", "axis_last"], ["last_index"]),
        node("GatherND", ["node_embeddings", "last_index"], ["h_last"], batch_dims=1),
        node("Reshape", ["range_norm", "column_shape"], ["range_column"]),
        node("Div", ["remaining_range", "range_column"], ["remaining_ratio"]),
        node("Unsqueeze", ["remaining_ratio", "axis_last"], ["ratio_feature"]),
        node("Unsqueeze", ["remaining_range", "axis_last"], ["range_feature"]),
        node("Concat", ["h_last", "ratio_feature", "range_feature"], ["step_features"], axis=-1),
        node("MatMul", ["step_features", "w_step_t"], ["step_query"]),
        node("Unsqueeze", ["graph_context", "axis_1"], ["context_row"]),
        node("Add", ["step_query", "context_row"], ["query"]),
        # glimpse: masked multi-head attention of the query over the nodes
        node("Reshape", ["query", "heads_shape"], ["query_heads"]),
        node("Transpose", ["query_heads"], ["q"], perm=[0, 2, 1, 3]),  # (B, H, R, dk)
        node("Transpose", ["glimpse_key"], ["key_t"], perm=[0, 1, 3, 2]),
        node("MatMul", ["q", "key_t"], ["compat_raw"]),
        node("Mul", ["compat_raw", "glimpse_scale"], ["compat"]),
        node("Where", ["mask", "zero", "minus_inf"], ["mask_bias"]),  # (B, R, N)
        node("Unsqueeze", ["mask_bias", "axis_1"], ["mask_bias_heads"]),
        node("Add", ["compat", "mask_bias_heads"], ["compat_masked"]),
        node("Softmax", ["compat_masked"], ["attention"], axis=-1),
        node("MatMul", ["attention", "glimpse_val"], ["glimpse_heads"]),  # (B, H, R, dk)
        node("Transpose", ["glimpse_heads"], ["glimpse_rows"], perm=[0, 2, 1, 3]),
        node("Reshape", ["glimpse_rows", "model_shape"], ["glimpse_cat"]),
        node("MatMul", ["glimpse_cat", "w_out_t"], ["glimpse"]),
        # logits = clip * tanh(glimpse . logit_key / sqrt(d)), masked, log-softmax
        node("Transpose", ["logit_key"], ["logit_key_t"], perm=[0, 2, 1]),
        node("MatMul", ["glimpse", "logit_key_t"], ["logits_raw"]),
        node("Mul", ["logits_raw", "logit_scale"], ["logits_scaled"]),
        node("Tanh", ["logits_scaled"], ["logits_tanh"]),
        node("Mul", ["logits_tanh", "tanh_clip"], ["logits"]),
        node("Add", ["logits", "mask_bias"], ["logits_masked"]),
        node("LogSoftmax", ["logits_masked"], ["log_probs"], axis=-1),
    ]
    f32, i64 = TensorProto.FLOAT, TensorProto.INT64
    inputs = [
        helper.make_tensor_value_info("node_embeddings", f32, ["batch", "nodes", d]),
        helper.make_tensor_value_info("glimpse_key", f32, ["batch", heads, "nodes", dk]),
        helper.make_tensor_value_info("glimpse_val", f32, ["batch", heads, "nodes", dk]),
        helper.make_tensor_value_info("logit_key", f32, ["batch", "nodes", d]),
        helper.make_tensor_value_info("graph_context", f32, ["batch", d]),
        helper.make_tensor_value_info("range_norm", f32, ["batch"]),
        helper.make_tensor_value_info("last_node", i64, ["batch", "rollouts"]),
        helper.make_tensor_value_info("remaining_range", f32, ["batch", "rollouts"]),
        helper.make_tensor_value_info("mask", TensorProto.BOOL, ["batch", "rollouts", "nodes"]),
    ]
    outputs = [helper.make_tensor_value_info("log_probs", f32, ["batch", "rollouts", "nodes"])]
    initializers = [numpy_helper.from_array(value, name) for name, value in consts.items()]
    graph = helper.make_graph(nodes, "decoder_step", inputs, outputs, initializers)
    model = helper.make_model(
        graph, opset_imports=[helper.make_opsetid("", opset)], producer_name="uav-route"
    )
    model.ir_version = min(model.ir_version, 8)
    onnx.checker.check_model(model, full_check=True)
    return model
