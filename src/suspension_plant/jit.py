"""numba's `njit`, with a compiled-code cache that goes stale with the source of every kernel.

numba stamps a cached function with the source of its own file only: a kernel whose callee in
another module changed (the plant's `derivatives` calling `hydraulics`, a strut law calling
`actuator_model` and `suspension_plant.geometry`) loads its old machine code and gives the old
numbers without a word (seen here: a 3-seed mean Jc of 0.638 from a stale cache where the
source gives 0.636). Every module of the core packages that compiles a kernel takes `njit` from
here: importing this module puts, in front of numba's own locators, locators for the functions
of those packages whose stamp is also a hash of every module of both packages, so a change to
any of them recompiles every kernel once. numba's locators are found through its cache
implementation's class attribute `CacheImpl._locator_classes` (numba is pinned: see pyproject.toml).
"""

import functools
import hashlib
from pathlib import Path

from numba import njit
from numba.core.caching import CacheImpl, InTreeCacheLocator, UserProvidedCacheLocator, UserWideCacheLocator

#: the packages whose modules hold kernels and the functions they call
PACKAGES = (Path(__file__).resolve().parent, Path(__file__).resolve().parents[1] / "suspension_controller")


def sources_stamp(roots):
    """A hash (hex) of the path (relative to its root's parent) and content of every .py file
    under the directories `roots`."""
    digest = hashlib.sha256()
    for root in roots:
        for path in sorted(Path(root).rglob("*.py")):
            digest.update(path.relative_to(Path(root).parent).as_posix().encode() + b"\0")
            digest.update(path.read_bytes() + b"\0")
    return digest.hexdigest()


@functools.lru_cache(maxsize=1)
def kernel_sources_stamp():
    """`sources_stamp` of PACKAGES, once per process (the source does not change under a run)."""
    return sources_stamp(PACKAGES)


def _in_packages(py_file):
    path = Path(py_file).resolve()
    return any(root in path.parents for root in PACKAGES)


class _PackageStamped:
    """A locator of numba's, for the functions of PACKAGES only, stamped with their sources too."""

    def get_source_stamp(self):
        return super().get_source_stamp(), kernel_sources_stamp()

    @classmethod
    def from_function(cls, py_func, py_file):
        return super().from_function(py_func, py_file) if _in_packages(py_file) else None


LOCATORS = tuple(type(f"PackageStamped{base.__name__}", (_PackageStamped, base), {})
                 for base in (UserProvidedCacheLocator, InTreeCacheLocator, UserWideCacheLocator))
if not any(issubclass(c, _PackageStamped) for c in CacheImpl._locator_classes):
    CacheImpl._locator_classes[:0] = LOCATORS

__all__ = ["LOCATORS", "PACKAGES", "kernel_sources_stamp", "njit", "sources_stamp"]
