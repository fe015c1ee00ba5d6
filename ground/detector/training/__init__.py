"""Training a network: samples (``dataset``), augmentation (``augment``), the YOLOv7 ``loss``, the
weights' moving average (``ema``) and the training loop (``train``); torch is imported by the
modules that need it, not by this package."""
