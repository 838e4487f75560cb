"""The registry of built-in cases: the names ``hybrid run CASE`` and ``hybrid list`` know.

A case registers itself where it is declared, with :func:`register_case` on its builder
(a function returning a :class:`~hybrid.simulation.case.Case`); there is no central list.
The registry finds the declarations by importing every ``*_case`` module of the
:mod:`hybrid.cases` package (found with :mod:`pkgutil`, so a new file is enough). Those
modules import the solvers only inside their builders and reports, which keeps
``hybrid list`` and ``hybrid --help`` fast; the ``make_*`` functions (the Python API) live
in the solver-importing modules next to them (``standing_wave_fv.py`` beside
``standing_wave_case.py``); see docs/decisions.md, "Cases register themselves in light
`*_case` modules".
"""
from __future__ import annotations

import importlib
import importlib.machinery
import importlib.util
import pkgutil
from pathlib import Path
from typing import Callable, Mapping, Sequence

from hybrid.simulation.case import (Case, CaseSpec, Parameter, declare_case, load_case_file,
                                    spec_of)
from hybrid.simulation.run import optional_import

REGISTRATION_SUFFIX = "_case"

_REGISTRY: dict[str, CaseSpec] = {}
_REQUIREMENTS: dict[str, tuple[str, ...]] = {}
_discovered = False


def register_case(name: str, *, description: str, parameters: Sequence[Parameter] = (),
                  stop_time: float | None = None, max_stop_time: float = 1e6,
                  time_unit: str = "", requires: Sequence[str] = ()) -> Callable:
    """Decorator: declare a case builder (see :func:`~hybrid.simulation.case.declare_case`)
    and register it under ``name``. ``requires`` lists the modules the builder imports,
    so that an installation without them lists the case as unavailable."""

    def decorate(function: Callable[..., Case]) -> Callable[..., Case]:
        declare_case(name, description=description, parameters=parameters,
                     stop_time=stop_time, max_stop_time=max_stop_time,
                     time_unit=time_unit)(function)
        spec = spec_of(function)
        known = _REGISTRY.get(name)
        if known is not None and known.source != spec.source:
            raise ValueError(f"case name {name!r} is registered twice: by {known.source} "
                             f"and by {spec.source}")
        _REGISTRY[name] = spec
        _REQUIREMENTS[name] = tuple(requires)
        return function

    return decorate


def discover(package: str = "hybrid.cases") -> None:
    """Import every registration module (``*_case``) of ``package``, once."""
    global _discovered
    if _discovered:
        return
    root = importlib.import_module(package)
    for module in pkgutil.iter_modules(root.__path__):
        if module.name.endswith(REGISTRATION_SUFFIX):
            importlib.import_module(f"{package}.{module.name}")
    _discovered = True


def rediscover() -> None:
    """Discover again (after a registration module was added to the package's path)."""
    global _discovered
    _discovered = False
    discover()


def available(spec: CaseSpec) -> tuple[bool, str]:
    """Whether the case's solver modules exist in this installation (and why not)."""
    for module in _REQUIREMENTS.get(spec.name, ()):
        if not _module_exists(module):
            return False, f"needs {module}, which is not installed"
    return True, ""


def _module_exists(name: str) -> bool:
    """Whether module ``name`` can be found, without importing it or its packages
    (``importlib.util.find_spec`` would run the packages' ``__init__``)."""
    head, *rest = name.split(".")
    spec = importlib.util.find_spec(head)
    for depth in range(len(rest)):
        locations = None if spec is None else spec.submodule_search_locations
        if not locations:
            return False
        spec = importlib.machinery.PathFinder.find_spec(
            ".".join([head, *rest[:depth + 1]]), list(locations))
    return spec is not None


def list_cases(include_unavailable: bool = False) -> list[CaseSpec]:
    """The registered cases (those whose optional dependencies are missing only when
    ``include_unavailable``)."""
    discover()
    return [spec for spec in _REGISTRY.values() if include_unavailable or available(spec)[0]]


def case_names(include_unavailable: bool = False) -> list[str]:
    """The names of :func:`list_cases`."""
    return [spec.name for spec in list_cases(include_unavailable)]


def get_case(name: str) -> CaseSpec:
    """The case called ``name``; ``ValueError`` listing the known cases otherwise."""
    discover()
    spec = _REGISTRY.get(name)
    if spec is None:
        raise ValueError(f"case = {name!r} is not a known case; known cases: "
                         f"{', '.join(case_names())}")
    ok, why = available(spec)
    if not ok:
        raise ValueError(f"case {name!r} is not available: {why}")
    return spec


def cli_flags(specs: Sequence[CaseSpec] | None = None) -> dict[str, list[tuple[str, Parameter]]]:
    """Command-line flags (``resolution``, ``re``) and the case parameters they set."""
    flags: dict[str, list[tuple[str, Parameter]]] = {}
    for spec in specs if specs is not None else list_cases(include_unavailable=True):
        for parameter in spec.parameters:
            if parameter.cli_flag:
                flags.setdefault(parameter.cli_flag, []).append((spec.name, parameter))
    return flags


SCENE_FILE_SUFFIX = ".toml"


def is_case_file(source: str) -> bool:
    """Whether ``source`` names a Python case file (``FILE.py`` or ``FILE.py:FUNCTION``)."""
    return source.endswith(".py") or ".py:" in source


def is_scene_file(source: str) -> bool:
    return source.endswith(SCENE_FILE_SUFFIX)


def find_case(source: str, settings: Mapping[str, str] | None = None) -> CaseSpec:
    """The spec of a built-in case name, a Python case file or a scene file (TOML).

    A scene file's parameters are its own (checked by ``hybrid.setup.scene_file``):
    ``settings`` go to its loader, and the spec takes none itself."""
    if is_case_file(source):
        return load_case_file(source)
    if is_scene_file(source):
        return scene_file_spec(source, settings)
    return get_case(source)


def scene_file_spec(path: str, settings: Mapping[str, str] | None = None) -> CaseSpec:
    """A spec that builds the case of a TOML scene file with
    ``hybrid.setup.scene_file.load_case(path, settings)``."""
    file = Path(path)
    if not file.is_file():
        raise ValueError(f"scene file {path!r} does not exist")
    load_case = optional_import("hybrid.setup.scene_file", "load_case")
    if load_case is None:
        raise ValueError(f"scene file {path!r} needs hybrid.setup.scene_file, which this "
                         "installation does not have")
    overrides = dict(settings or {})

    def build() -> Case:
        return load_case(file, overrides or None)

    return CaseSpec(name=file.stem, description=f"the scene of {path}", parameters=(),
                    build=build, source=str(file.resolve()))
