"""The person detector: YOLOv7-tiny and YOLOv7, training, evaluation, export and inference backends.

Inference (``backends``, ``letterbox``, ``postprocess``, ``nms``) needs numpy (and OpenCV for
resizing) with onnxruntime; torch is needed only to train, evaluate torch weights and export.
"""
