"""Offline trainer (PyTorch): attention policy, RL training, ONNX export."""
