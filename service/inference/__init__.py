"""The inference engine: ONNX policy sessions, decoding strategies and the latency-budget planner.

numpy and onnxruntime only; the serving process never imports torch.
"""
