"""A package's public names imported on first use (PEP 562): the ``__getattr__`` and ``__dir__`` of
``granular`` and ``granular.study``, from a table of where each name lives. A name imported so must not
share its name with a submodule of the package, unless it is that module (``granular.closures``):
importing the submodule would set the package's attribute to the module."""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping


def attach(package: dict, home: Mapping[str, tuple[str, ...]]) -> tuple[Callable, Callable]:
    """``(__getattr__, __dir__)`` for the package whose globals are ``package``.

    ``home`` maps each public name to ``(module,)`` or ``(module, attribute)``: the module relative to
    the package, the name it has there (the same name when left out). A name that is its module's own
    is the module. Other names are tried as submodules (``granular.study.design``)."""
    name_of_package = package["__name__"]

    def __getattr__(name: str):
        if name in home:
            module_name, *attribute = home[name]
            module = importlib.import_module(f".{module_name}", name_of_package)
            value = module if module_name == name else getattr(module, attribute[0] if attribute else name)
            package[name] = value
            return value
        try:
            return importlib.import_module(f".{name}", name_of_package)
        except ModuleNotFoundError as err:
            if err.name != f"{name_of_package}.{name}":
                raise
        raise AttributeError(f"module {name_of_package!r} has no attribute {name!r}")

    def __dir__() -> list[str]:
        return sorted({*package, *package["__all__"]})

    return __getattr__, __dir__
