"""The benchmark scripts as modules, for the tests that build campaigns with their generators.

Not a test module (pytest collects ``test_*.py`` only); the tests import it by name, as pytest puts
this folder on ``sys.path``.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path


def benchmark_module(name: str = "identify_accuracy"):
    """A benchmark script of benchmarks/ (default identify_accuracy.py), for its campaign generator."""
    if name in sys.modules:
        return sys.modules[name]
    path = Path(__file__).resolve().parents[1] / "benchmarks" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module               # its dataclasses look their module up there
    spec.loader.exec_module(module)
    return module
