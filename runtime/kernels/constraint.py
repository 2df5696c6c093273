"""Generated constraint kernels as Python objects: Φ(w, p), Φ_w and H_w(λ) on markers.

A constraint folder (``generated/constraints/<name>/`` for the built-ins, or any folder written by
``ancfgen generate`` from a file defining CONSTRAINTS) holds ``<name>.c``, ``<name>.h``,
``manifest.json`` and ``formulas.md``, checked and compiled through the same kernel cache as the
elements (element.py, compile.py). This module never imports sympy.
"""
from __future__ import annotations

import hashlib
import os
from functools import cached_property, lru_cache
from pathlib import Path

import numpy as np

from ..errors import ElementIntegrityError, ElementNotFoundError, KernelArgumentError
from .element import _IDENTIFIER, ENV_PATH, _package_generated, read_manifest

SUBFOLDER = "constraints"


def search_path() -> list[Path]:
    """Where constraints are looked up by name: $ANCFGEN_ELEMENT_PATH folders (and their
    ``constraints/``), then the built-ins."""
    extra = [Path(p) for p in os.environ.get(ENV_PATH, "").split(os.pathsep) if p]
    out = []
    for root in extra:
        out += [root, root / SUBFOLDER]
    return out + [_package_generated() / SUBFOLDER]


def available() -> list[str]:
    names = []
    for root in search_path():
        if root.is_dir():
            for d in sorted(root.iterdir()):
                if _IDENTIFIER.fullmatch(d.name) and _is_constraint(d) and d.name not in names:
                    names.append(d.name)
    return names


def _is_constraint(folder: Path) -> bool:
    """Whether ``folder`` holds a constraint's manifest (a damaged or foreign one is not: it is the
    element reader's to report)."""
    if not (folder / "manifest.json").is_file():
        return False
    try:
        man = read_manifest(folder / "manifest.json")
    except ElementNotFoundError:
        return False
    return isinstance(man, dict) and man.get("kind") == "constraint"


def find(name_or_path: str | os.PathLike) -> Path:
    p = Path(name_or_path)
    if (p / "manifest.json").is_file():
        return p
    if _IDENTIFIER.fullmatch(str(name_or_path)):
        for root in search_path():
            if _is_constraint(root / str(name_or_path)):
                return root / str(name_or_path)
    raise ElementNotFoundError(f"no generated constraint {str(name_or_path)!r} (available: {', '.join(available())}); "
                               "define it in a file with CONSTRAINTS and run `ancfgen generate FILE --out DIR`, then "
                               f"add DIR to ${ENV_PATH}")


class ConstraintKernel:
    """A generated constraint type: sizes and markers from the manifest, kernels compiled on first use."""

    def __init__(self, directory: str | os.PathLike):
        self.directory = Path(directory)
        where = self.directory / "manifest.json"
        man = read_manifest(where)
        try:
            if man["kind"] != "constraint" or not _IDENTIFIER.fullmatch(man["name"]):
                raise ValueError("not a constraint manifest")
            self.name: str = man["name"]
            self.m: int = int(man["m"])
            self.n_eq: int = int(man["n_equations"])
            self.n_w: int = int(man["n_w"])
            self.markers: list[dict] = list(man["markers"])
            self.params: list[str] = list(man["params"])
            self.drive: list[str] = list(man["drive"])
            self.equations: list[str] = list(man["equations"])
            self.linear: bool = bool(man["linear"])
            self.files: dict = dict(man["files"])
        except (KeyError, TypeError, ValueError) as exc:
            raise ElementIntegrityError(f"{where}: malformed constraint manifest ({exc}); regenerate it") from None
        if self.m not in (2, 3) or self.n_w != self.m * len(self.markers) or len(self.equations) != self.n_eq:
            raise ElementIntegrityError(f"{where}: inconsistent sizes; regenerate the constraint")
        self.manifest = man

    def __repr__(self) -> str:
        return f"ConstraintKernel({self.name!r}, {self.n_eq} equations on {[mk['name'] for mk in self.markers]})"

    def _verified(self, fname: str) -> str:
        path = self.directory / fname
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as exc:
            raise ElementIntegrityError(f"{path}: {exc.strerror}; regenerate the constraint") from None
        if hashlib.sha256(text.encode()).hexdigest() != self.files.get(fname):
            raise ElementIntegrityError(f"{path} differs from what its manifest records (edited by hand?); "
                                        "regenerate the constraint")
        return text

    @property
    def c_source(self) -> str:
        return self._verified(f"{self.name}.c")

    @property
    def formulas(self) -> str:
        return self._verified("formulas.md")

    def summary(self) -> str:
        man = self.manifest
        return "\n".join([
            f"{self.name}: {man.get('description', '')}",
            f"  constraint, m = {self.m}, {self.n_eq} equations: {', '.join(self.equations)}",
            f"  markers: {', '.join(mk['name'] + ' (' + mk['kind'] + ')' for mk in self.markers)}",
            f"  params: {', '.join(self.params) or 'none'}" + (f"; driven by f(t): {', '.join(self.drive)}" if self.drive else ""),
            f"  linear in the markers: {'yes (no tangent term)' if self.linear else 'no'}",
            f"  reference: {man.get('reference') or '—'}",
            f"  defined in {man.get('defined_in')}, ancfgen {man.get('generator_version')}, sympy {man.get('sympy_version')}",
            *(f"  file: {self.directory / fn}" for fn in sorted(self.files)),
        ])

    @cached_property
    def module(self):
        from .compile import load_module
        mod = load_module(self.name, self._verified(f"{self.name}.c"), self._verified(f"{self.name}.h"))
        out = mod.ffi.new("int[4]")
        getattr(mod.lib, f"{self.name}_sizes")(out)
        if list(out) != [self.n_eq, self.n_w, len(self.params), self.m]:
            raise ElementIntegrityError(f"{self.directory}: the compiled sizes {list(out)} differ from the manifest's; "
                                        "regenerate the constraint")
        return mod

    def _ptr(self, a: np.ndarray, writable: bool = False):
        return self.module.ffi.from_buffer("double[]", a, require_writable=writable)

    def _inputs(self, w, par) -> tuple[int, np.ndarray, np.ndarray]:
        w = np.ascontiguousarray(w, dtype=float)
        if w.ndim != 2 or w.shape[1] != self.n_w:
            raise KernelArgumentError(f"{self.name}: w must be (n, {self.n_w}), got {w.shape}")
        n = w.shape[0]
        if not self.params:
            return n, w, np.zeros((n, 1))  # a pointer the kernels never read
        par = np.ascontiguousarray(par, dtype=float)
        if par.shape != (n, len(self.params)):
            raise KernelArgumentError(f"{self.name}: par must be ({n}, {len(self.params)}), got {par.shape}")
        return n, w, par

    def phi(self, w, par) -> np.ndarray:
        n, w, par = self._inputs(w, par)
        out = np.empty((n, self.n_eq))
        getattr(self.module.lib, f"{self.name}_phi")(n, self._ptr(w), self._ptr(par), self._ptr(out, True))
        return out

    def jacobian(self, w, par) -> tuple[np.ndarray, np.ndarray]:
        """(Φ (n, n_eq), Φ_w (n, n_eq, n_w))."""
        n, w, par = self._inputs(w, par)
        phi, J = np.empty((n, self.n_eq)), np.empty((n, self.n_eq, self.n_w))
        getattr(self.module.lib, f"{self.name}_jacobian")(n, self._ptr(w), self._ptr(par), self._ptr(phi, True),
                                                           self._ptr(J, True))
        return phi, J

    def hessian(self, w, par, lam) -> np.ndarray:
        """H_w(λ) = Σ_i λ_i ∂²Φ_i/∂w² (n, n_w, n_w)."""
        n, w, par = self._inputs(w, par)
        lam = np.ascontiguousarray(lam, dtype=float).reshape(n, self.n_eq)
        H = np.empty((n, self.n_w, self.n_w))
        getattr(self.module.lib, f"{self.name}_hessian")(n, self._ptr(w), self._ptr(par), self._ptr(lam),
                                                          self._ptr(H, True))
        return H


@lru_cache(maxsize=None)
def _load(path: str) -> ConstraintKernel:
    return ConstraintKernel(path)


# name → kernel per value of $ANCFGEN_ELEMENT_PATH: find() reads and checks the manifests of the
# search path (~2 ms a call, and a model looks a kind up once per joint); a hit stands while no
# folder of that name has appeared before its root (find()'s order) and its manifest is there
_by_name: dict[tuple[str, str], tuple[ConstraintKernel, str, int]] = {}


def load_constraint(name_or_path: str | os.PathLike) -> ConstraintKernel:
    """The constraint kernel of that name (built-in or on $ANCFGEN_ELEMENT_PATH) or folder."""
    if isinstance(name_or_path, str) and _IDENTIFIER.fullmatch(name_or_path):
        key = (name_or_path, os.environ.get(ENV_PATH, ""))
        hit = _by_name.get(key)
        if hit is not None and not os.path.isfile(os.path.join(name_or_path, "manifest.json")) \
                and os.path.isfile(hit[1]) and not any(
                    os.path.isfile(os.path.join(root, name_or_path, "manifest.json"))
                    for root in search_path()[:hit[2]]):
            return hit[0]
        found = find(name_or_path)
        k = _load(str(found.resolve()))
        roots = search_path()
        if found.parent in roots:
            _by_name[key] = (k, str(found / "manifest.json"), roots.index(found.parent))
        return k
    return _load(str(find(name_or_path).resolve()))


def forget_lookups() -> None:
    """Forget the name → constraint lookups (after a constraint was published on the search path)."""
    _by_name.clear()
