"""Make a module callable as its main function.

``nestdesign.tune``, ``nestdesign.simulate`` and ``nestdesign.discretize`` are both sub-modules
and the package's main functions of the same names.  Python binds a package attribute to the
sub-module when the sub-module is imported, so a plain function export would be replaced by the
module as soon as anything imports it.  Instead the module itself becomes callable:
``nestdesign.tune(spec)`` calls :func:`nestdesign.tune.tune`, and ``nestdesign.tune.TuningResult``
is still the module's attribute.
"""

from __future__ import annotations

import functools
import sys
import types
from typing import Any, Callable

__all__ = ["make_module_callable"]


def make_module_callable(module_name: str, func: Callable[..., Any]) -> None:
    """Let ``sys.modules[module_name](...)`` call ``func`` (docstring and signature kept)."""
    module = sys.modules[module_name]

    class CallableModule(types.ModuleType):
        @functools.wraps(func)
        def __call__(self, *args: Any, **kwargs: Any) -> Any:
            return func(*args, **kwargs)

    CallableModule.__name__ = f"CallableModule[{module_name}]"
    module.__class__ = CallableModule
    module.__signature__ = getattr(func, "__signature__", None) or __import__("inspect").signature(func)
