"""numba's cache of the compiled kernels goes stale with the source of every module of the core
packages, not only with the kernel's own file (`suspension_plant.jit`): a kernel of one module
whose callee in another changed would load its old machine code otherwise."""

import importlib
import pkgutil

import suspension_controller
import suspension_plant
from suspension_plant.jit import LOCATORS, PACKAGES, kernel_sources_stamp, sources_stamp


def test_the_stamp_changes_with_any_file_of_the_packages(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    for package in (a, b / "sub"):
        package.mkdir(parents=True)
    (a / "kernel.py").write_text("def f(): return g()\n")
    (b / "sub" / "callee.py").write_text("def g(): return 1\n")
    first = sources_stamp([a, b])
    assert sources_stamp([a, b]) == first
    (b / "sub" / "callee.py").write_text("def g(): return 2\n")   # the callee's module only
    changed = sources_stamp([a, b])
    assert changed != first
    (b / "new.py").write_text("")
    assert sources_stamp([a, b]) not in (first, changed)


def _kernels():
    """Every numba dispatcher defined in a module of the core packages that compile kernels."""
    from numba.core.registry import CPUDispatcher
    found = []
    for package in (suspension_plant, suspension_controller):
        for info in pkgutil.walk_packages(package.__path__, package.__name__ + "."):
            module = importlib.import_module(info.name)
            found += [(info.name, name, f) for name, f in vars(module).items()
                      if isinstance(f, CPUDispatcher) and f.py_func.__module__ == info.name]
    return found


def test_every_kernel_is_cached_with_the_stamp_of_both_packages():
    kernels = _kernels()
    assert len(kernels) > 30 and {m for m, _, _ in kernels} >= {"suspension_plant.model", "suspension_controller.sliding"}
    assert {p.name for p in PACKAGES} == {"suspension_plant", "suspension_controller"}
    for module, name, kernel in kernels:
        locator = kernel._cache._impl.locator
        assert isinstance(locator, LOCATORS), (module, name, type(locator))
        own, packages = locator.get_source_stamp()
        assert packages == kernel_sources_stamp() == sources_stamp(PACKAGES), (module, name)
