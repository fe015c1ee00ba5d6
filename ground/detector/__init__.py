"""The person detector: YOLOv7-tiny and YOLOv7, training, evaluation, export and inference backends.

Sub-packages: ``model`` (the layer tables, blocks, detect head, builder and weights files; torch),
``inference`` (letterbox, NMS, post-processing, the backends and ONNX export), ``training`` (data
set, augmentation, loss, EMA, the training loop) and ``evaluation`` (COCO AP near/far, plots).
Inference (``inference.backends``, ``letterbox``, ``postprocess``, ``nms``) needs numpy (and OpenCV
for resizing) with onnxruntime; torch is needed only to train, evaluate torch weights and export.
The shipped weights are in ``weights/``.
"""
