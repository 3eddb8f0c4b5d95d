"""Every public figure function of a ``varact.viz`` module is reachable from ``varact.viz``."""

import importlib
import pkgutil

import varact.viz


def _public_modules():
    for info in pkgutil.iter_modules(varact.viz.__path__):
        if not info.name.startswith("_"):
            yield importlib.import_module(f"varact.viz.{info.name}")


def test_every_plot_function_is_exported_from_the_package():
    missing = []
    for module in _public_modules():
        for name in getattr(module, "__all__", ()):
            if name.startswith(("plot_", "save_")) and name not in varact.viz.__all__:
                missing.append(f"{module.__name__}.{name}")
    assert not missing, f"not exported from varact.viz: {missing}"


def test_exported_names_are_the_module_objects():
    for module in _public_modules():
        for name in getattr(module, "__all__", ()):
            if name in varact.viz.__all__:
                assert getattr(varact.viz, name) is getattr(module, name)
