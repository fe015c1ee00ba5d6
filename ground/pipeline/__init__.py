"""The ground unit's real-time pipeline: camera → detector → distance → localization → tracking → broadcast.

Modules: ``types`` (values between stages, the detector protocol), ``sources`` (cameras, files,
folders, the renderer), ``detectors`` (YOLOv7 through a backend, with the circle crop; the oracle),
``stages`` (the per-frame work), ``health`` (the pad's health), ``slots`` (bounded hand-offs),
``runner`` (the threads), ``build`` (assembly from a configuration), ``annotate`` (output video),
``settings`` (the ``PDG_*`` parameters as the pipeline uses them). The closed loop's camera
perception is in ``panodock.harness.sim.camera``.
"""
