"""Running a network: ``letterbox``, ``nms`` and ``postprocess`` (numpy only), the torch, ONNX
Runtime and TensorRT ``backends`` (each imports its runtime itself) and ONNX ``export`` (torch)."""
