"""``panodock train|eval|export TARGET``: the ground unit's model work, one module per target.

Each target module has ``add_arguments(parser)`` and ``run(args) -> int`` and imports torch,
xgboost or OpenCV only inside ``run``.
"""

from __future__ import annotations

import argparse
import importlib

GROUPS = {
    "train": ("train a ground-unit model", {"detector": "ground.detector.training.train_cli",
                                            "distance": "ground.distance.train_cli"}),
    "eval": ("evaluate a ground-unit model", {"detector": "ground.detector.evaluation.eval_cli",
                                              "distance": "ground.distance.eval_cli",
                                              "localization": "ground.localization.eval_cli",
                                              "drone-fix": "ground.drone_fix.eval_cli"}),
    "export": ("export a model for deployment", {"onnx": "ground.detector.inference.export_cli"}),
}


def register(sub: argparse._SubParsersAction) -> None:
    for group, (help_text, targets) in GROUPS.items():
        p = sub.add_parser(group, help=help_text, description=help_text)
        targets_sub = p.add_subparsers(dest="target", metavar="TARGET")
        targets_sub.required = True
        for target, module_name in targets.items():
            try:
                module = importlib.import_module(module_name)
            except ModuleNotFoundError as exc:
                if exc.name and module_name.startswith(exc.name):
                    continue  # not built yet
                raise
            t = targets_sub.add_parser(target, help=((module.__doc__ or "").strip().splitlines() or [target])[0],
                                       description=module.__doc__,
                                       formatter_class=argparse.RawDescriptionHelpFormatter)
            module.add_arguments(t)
            t.set_defaults(func=module.run)
