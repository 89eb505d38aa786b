"""Modules loaded on first use, so that ``workcycle --help`` loads neither numba, MuJoCo nor
Rerun."""

from __future__ import annotations

import importlib.util
import sys


def lazy(name: str):
    """The module ``name``, executed on first use of one of its attributes (importlib's
    LazyLoader): the commands load numba, MuJoCo and Rerun only where they use them, and
    ``workcycle --help`` none of them."""
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.find_spec(name)
    spec.loader = importlib.util.LazyLoader(spec.loader)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module
