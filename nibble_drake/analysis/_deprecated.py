"""Deprecated aliases of moved analysis modules (issue 19), kept for one release.

A module that moved leaves behind a thin module at its old path that calls
:func:`moved`: importing the old path warns (``DeprecationWarning``) and every name,
public or private, is looked up on the new module, so ``from old import name``,
``old.name`` and ``"old:function"`` case-function strings keep working. Nothing in the
package imports the old paths (``tests/test_import_graph.py``).
"""

import importlib
import warnings


def moved(old, new):
    """Warn that ``old`` moved to ``new``; returns ``(module, __getattr__, __dir__, __all__)``
    for the old module's globals."""
    module = importlib.import_module(new)
    warnings.warn(f"{old} is deprecated and will be removed after one release: import {new}",
                  DeprecationWarning, stacklevel=2)

    def __getattr__(name):
        try:
            return getattr(module, name)
        except AttributeError:
            raise AttributeError(f"module {old!r} (moved to {new!r}) has no attribute "
                                 f"{name!r}") from None

    def __dir__():
        return dir(module)

    names = getattr(module, "__all__", [n for n in dir(module) if not n.startswith("_")])
    return module, __getattr__, __dir__, list(names)
