"""What a run is made of: the :class:`Case` a builder returns, the typed :class:`Parameter`
a case takes, and the :class:`CaseSpec` that validates parameters before anything is built.

A case builder is a plain function whose keyword parameters are the case's parameters and
which returns a :class:`Case`::

    def channel(resolution: int = 20, re: float = 20.0) -> Case:
        return Case(name="channel", model=make_model(resolution, re), stop_time=2.0)

:func:`spec_from_function` reads the parameters from the signature (defaults and type
hints); :func:`declare_case` adds what a signature cannot say (ranges, units, help, the stop
time) with the same :class:`Parameter` type the built-in cases use. The built-in cases are
registered in :mod:`hybrid.cases.registry`; a user's file is read by :func:`load_case_file`.
"""
from __future__ import annotations

import importlib.util
import inspect
import math
import sys
import typing
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

_TYPE_NAMES = {int: "an integer", float: "a number", bool: "true or false", str: "a string"}

Bounds = Mapping[str, "tuple[float | None, float | None]"]
Report = Callable[[Path, Mapping[str, np.ndarray], Any], "Mapping[str, Any] | None"]


@dataclass(frozen=True)
class Parameter:
    """A typed case parameter. ``minimum``/``maximum`` are inclusive; ``choices`` limits a
    string parameter; ``cli_flag`` names the ``hybrid run`` flag (``resolution``, ``re``)
    that sets it besides ``--set NAME=VALUE``."""

    name: str
    kind: type
    default: Any
    help: str = ""
    unit: str = ""
    minimum: float | None = None
    maximum: float | None = None
    choices: tuple[str, ...] | None = None
    cli_flag: str | None = None

    def range_text(self) -> str:
        if self.choices:
            return "one of " + ", ".join(self.choices)
        if self.kind is bool:
            return "true or false"
        if self.kind is str:
            return "any text"
        low = "-inf" if self.minimum is None else f"{self.minimum:g}"
        high = "inf" if self.maximum is None else f"{self.maximum:g}"
        return f"[{low}, {high}]"

    def describe(self) -> str:
        unit = f" [{self.unit}]" if self.unit else ""
        return f"{self.help or self.name}{unit}; default {self.default!r}, allowed " \
               f"{self.range_text()}"

    def convert(self, value: Any) -> Any:
        """The value as this parameter's type; a string (from the command line) is parsed."""
        kind_text = _TYPE_NAMES.get(self.kind, self.kind.__name__)
        fail = ValueError(f"parameter {self.name!r} = {value!r} must be {kind_text}, allowed "
                          f"{self.range_text()}")
        if self.kind is bool:
            if isinstance(value, (bool, np.bool_)):
                return bool(value)
            if isinstance(value, str) and value.lower() in ("true", "1", "yes", "on"):
                return True
            if isinstance(value, str) and value.lower() in ("false", "0", "no", "off"):
                return False
            raise fail
        if self.kind is int:
            if isinstance(value, (bool, np.bool_)):
                raise fail
            if isinstance(value, (int, np.integer)):
                return int(value)
            if isinstance(value, str):
                try:
                    return int(value.strip())
                except ValueError:
                    raise fail from None
            if isinstance(value, (float, np.floating)) and float(value).is_integer():
                return int(value)
            raise fail
        if self.kind is float:
            if isinstance(value, (bool, np.bool_)):
                raise fail
            if isinstance(value, (int, float, np.integer, np.floating)):
                return float(value)
            if isinstance(value, str):
                try:
                    return float(value.strip())
                except ValueError:
                    raise fail from None
            raise fail
        if self.kind is str:
            if isinstance(value, str):
                return value
            raise fail
        raise TypeError(f"parameter {self.name!r} has unsupported kind {self.kind!r}")

    def validate(self, value: Any) -> Any:
        """Convert and range-check ``value``; ``ValueError`` naming the parameter, its
        value and the allowed range otherwise."""
        converted = self.convert(value)
        unit = f" {self.unit}" if self.unit else ""
        if self.kind is float and not math.isfinite(converted):
            raise ValueError(f"parameter {self.name!r} = {value!r} is not finite; allowed "
                             f"{self.range_text()}{unit}")
        if self.kind in (int, float):
            if (self.minimum is not None and converted < self.minimum) or \
                    (self.maximum is not None and converted > self.maximum):
                raise ValueError(f"parameter {self.name!r} = {value!r} is outside the allowed "
                                 f"range {self.range_text()}{unit}")
        if self.choices is not None and converted not in self.choices:
            raise ValueError(f"parameter {self.name!r} = {value!r} is not allowed; allowed "
                             f"{self.range_text()}")
        return converted


@dataclass
class Case:
    """A built set-up, ready to run: the model (one object of the ``Model`` protocol), the
    parameters it was built from, the declared scene (``None`` for a case built without
    the setup layer), the default stop time, and an optional
    ``report(run_dir, history, model) -> dict`` writing the case's tables and figures
    after a run and returning its figures for ``results.json``.

    ``instability_bounds`` maps state arrays or diagnostics to ``(lower, upper)``; ``None``
    takes :func:`sound_speed_bounds` of the model."""

    name: str
    model: Any
    parameters: dict[str, Any] = field(default_factory=dict)
    scene: Any = None
    report: Report | None = None
    stop_time: float | None = None
    description: str = ""
    time_unit: str = ""
    instability_bounds: Bounds | None = None

    def bounds(self) -> dict[str, tuple[float | None, float | None]]:
        """The bounds beyond which a run of this case is declared unstable."""
        if self.instability_bounds is not None:
            return dict(self.instability_bounds)
        return sound_speed_bounds(self.model)


def sound_speed_bounds(model: Any) -> dict[str, tuple[float | None, float | None]]:
    """``|u|, |v| < c0 / 2`` on every SPH part of a model: past half the sound speed the
    weakly compressible model no longer holds, so such a velocity is a blow-up. The bounds
    name state arrays (``u``, ``sph.u``, ``<domain>.u``), which the instability check reads
    without computing a diagnostic. Models without an SPH part get none."""

    def half_c0(part: Any) -> float | None:
        c0 = getattr(getattr(part, "params", None), "c0", None)
        return None if c0 is None else 0.5 * float(c0)

    bounds: dict[str, tuple[float | None, float | None]] = {}
    parts: list[tuple[str, Any]] = []
    if getattr(model, "domains", None) is not None:
        parts = [(f"{name}.", domain) for name, domain in model.domains]
    elif getattr(model, "sph", None) is not None:
        parts = [("sph.", model.sph)]
    else:
        parts = [("", model)]
    for prefix, part in parts:
        limit = half_c0(part)
        if limit is not None:
            bounds[f"{prefix}u"] = (-limit, limit)
            bounds[f"{prefix}v"] = (-limit, limit)
    return bounds


@dataclass(frozen=True)
class CaseSpec:
    """How to build a case: its typed parameters, the builder, the stop time's default and
    range (``default_stop_time`` ``None``: the built :class:`Case` says, or ``--t-end``).
    Validation needs only the spec, so bad input is refused before anything is built."""

    name: str
    description: str
    parameters: tuple[Parameter, ...]
    build: Callable[..., Case]
    default_stop_time: float | None = None
    max_stop_time: float = 1e6
    time_unit: str = ""
    source: str = ""

    def parameter(self, name: str) -> Parameter:
        for parameter in self.parameters:
            if parameter.name == name:
                return parameter
        known = ", ".join(p.name for p in self.parameters) or "none"
        raise ValueError(f"case {self.name!r} has no parameter {name!r}; its parameters are: "
                         f"{known}")

    def defaults(self) -> dict[str, Any]:
        return {parameter.name: parameter.default for parameter in self.parameters}

    def validate(self, values: Mapping[str, Any] | None = None) -> dict[str, Any]:
        """All parameters (defaults filled in) converted and range-checked."""
        values = dict(values or {})
        for name in values:
            self.parameter(name)
        return {parameter.name: parameter.validate(values.get(parameter.name,
                                                              parameter.default))
                for parameter in self.parameters}

    def validate_stop_time(self, value: Any) -> float:
        """The stop time, range-checked against (0, max_stop_time]."""
        stop = Parameter("t_end", float, self.default_stop_time, "stop time", self.time_unit,
                         minimum=0.0, maximum=self.max_stop_time)
        converted = stop.validate(value)
        if converted <= 0.0:
            raise ValueError(f"parameter 't_end' = {value!r} is outside the allowed range "
                             f"(0, {self.max_stop_time:g}]")
        return converted

    def build_case(self, values: Mapping[str, Any] | None = None) -> Case:
        """Validate the parameters, build, and fill in what the builder left to the spec
        (name, parameters, description, stop time, time unit)."""
        parameters = self.validate(values)
        case = self.build(**parameters)
        if not isinstance(case, Case):
            raise TypeError(f"the builder of case {self.name!r} returned "
                            f"{type(case).__name__}, expected a hybrid.simulation.case.Case")
        return replace(case, name=case.name or self.name,
                       parameters={**parameters, **case.parameters},
                       description=case.description or self.description,
                       stop_time=case.stop_time if case.stop_time is not None
                       else self.default_stop_time,
                       time_unit=case.time_unit or self.time_unit)

    def build_model(self, values: Mapping[str, Any] | None = None) -> Any:
        """Validate the parameters, then build the case's model."""
        return self.build_case(values).model


# ---- specs from functions ----------------------------------------------------------------------
_SPEC_ATTRIBUTE = "__case_spec__"
# signature parameters of these names are also set by ``hybrid run --resolution / --re``
COMMON_FLAGS = ("resolution", "re")


def declare_case(name: str | None = None, *, description: str | None = None,
                 parameters: Sequence[Parameter] = (), stop_time: float | None = None,
                 max_stop_time: float = 1e6, time_unit: str = "") -> Callable:
    """Decorator: mark ``function`` as a case builder and say what its signature cannot
    (each :class:`Parameter` given replaces the one read from the signature by name; its
    default must equal the signature's). The spec is :func:`spec_of` the function."""

    def decorate(function: Callable[..., Case]) -> Callable[..., Case]:
        spec = spec_from_function(function, name=name, description=description,
                                  declared=parameters, stop_time=stop_time,
                                  max_stop_time=max_stop_time, time_unit=time_unit)
        setattr(function, _SPEC_ATTRIBUTE, spec)
        return function

    return decorate


def spec_of(function: Callable[..., Case]) -> CaseSpec:
    """The spec of a case builder: the declared one, else the one read from its signature."""
    spec = getattr(function, _SPEC_ATTRIBUTE, None)
    return spec if isinstance(spec, CaseSpec) else spec_from_function(function)


def spec_from_function(function: Callable[..., Case], name: str | None = None,
                       description: str | None = None, declared: Sequence[Parameter] = (),
                       stop_time: float | None = None, max_stop_time: float = 1e6,
                       time_unit: str = "") -> CaseSpec:
    """A :class:`CaseSpec` whose parameters are the function's keyword parameters: each
    needs a default; its kind is the type hint (``int``, ``float``, ``bool``, ``str``) or
    else the default's type; ``declared`` parameters add ranges, units, help and flags."""
    label = getattr(function, "__qualname__", repr(function))
    signature = inspect.signature(function)
    try:
        hints = typing.get_type_hints(function)
    except Exception:  # an unresolvable hint falls back to the default's type
        hints = {}
    by_name = {parameter.name: parameter for parameter in declared}
    unknown = sorted(set(by_name) - set(signature.parameters))
    if unknown:
        raise ValueError(f"case function {label!r} declares parameters {unknown} that are not "
                         f"in its signature ({', '.join(signature.parameters) or 'none'})")
    parameters = []
    for argument in signature.parameters.values():
        if argument.kind in (argument.VAR_POSITIONAL, argument.VAR_KEYWORD):
            raise ValueError(f"case function {label!r}: *{argument.name} is not allowed; "
                             "every case parameter needs a name and a default")
        if argument.default is argument.empty:
            raise ValueError(f"case function {label!r}: parameter {argument.name!r} has no "
                             "default; every case parameter needs one")
        kind = _parameter_kind(hints.get(argument.name), argument.default)
        if kind is None:
            raise ValueError(f"case function {label!r}: parameter {argument.name!r} = "
                             f"{argument.default!r} is not an int, float, bool or str")
        parameter = by_name.get(argument.name)
        if parameter is None:
            flag = argument.name if argument.name in COMMON_FLAGS else None
            parameter = Parameter(argument.name, kind, argument.default, cli_flag=flag)
        elif parameter.default != argument.default:
            raise ValueError(f"case function {label!r}: parameter {argument.name!r} declares "
                             f"default {parameter.default!r}, the signature "
                             f"{argument.default!r}")
        parameters.append(parameter)
    spec = CaseSpec(name=name or function.__name__.replace("_", "-"),
                    description=description if description is not None
                    else _first_paragraph(function.__doc__),
                    parameters=tuple(parameters), build=function,
                    default_stop_time=stop_time, max_stop_time=max_stop_time,
                    time_unit=time_unit, source=getattr(function, "__module__", ""))
    for parameter in spec.parameters:  # a default outside its own range is the author's bug
        parameter.validate(parameter.default)
    if stop_time is not None:
        spec.validate_stop_time(stop_time)
    return spec


def _parameter_kind(hint: Any, default: Any) -> type | None:
    if hint in (int, float, bool, str):
        return hint
    if isinstance(default, bool):
        return bool
    for kind in (int, float, str):
        if isinstance(default, kind):
            return kind
    return None


def _first_paragraph(text: str | None) -> str:
    return " ".join(inspect.cleandoc(text).split("\n\n")[0].split()) if text else ""


# ---- a user's case file ------------------------------------------------------------------------
CONVENTIONAL_NAME = "case"


def load_case_file(path: str | Path) -> CaseSpec:
    """The case a Python file defines: ``FILE`` or ``FILE:FUNCTION``. Without a function
    name the file must define exactly one case function: one marked by
    :func:`declare_case`, else one annotated to return :class:`Case`, else one named
    ``case`` (its spec then takes the file's name)."""
    text = str(path)
    function_name = None
    head, colon, tail = text.rpartition(":")
    if colon and head.endswith(".py") and tail.isidentifier():
        text, function_name = head, tail
    file = Path(text)
    if not file.is_file():
        raise ValueError(f"case file {text!r} does not exist")
    module_name = f"hybrid_case_file_{abs(hash(str(file.resolve())))}"
    loader_spec = importlib.util.spec_from_file_location(module_name, file)
    if loader_spec is None or loader_spec.loader is None:
        raise ValueError(f"case file {text!r} is not a Python module")
    module = importlib.util.module_from_spec(loader_spec)
    sys.modules[module_name] = module  # dataclasses and pickling look a module up by name
    try:
        loader_spec.loader.exec_module(module)
    except Exception as error:
        del sys.modules[module_name]
        raise ValueError(f"case file {text!r} failed to load: {type(error).__name__}: "
                         f"{error}") from error
    if function_name is not None:
        function = getattr(module, function_name, None)
        if not callable(function):
            raise ValueError(f"case file {text!r} defines no function {function_name!r}")
    else:
        function = _the_case_function(module, text)
    spec = spec_of(function)
    if function.__name__ == CONVENTIONAL_NAME and \
            getattr(function, _SPEC_ATTRIBUTE, None) is None:
        spec = replace(spec, name=file.stem.replace("_", "-"))  # "case" names nothing
    return replace(spec, source=str(file.resolve()) +
                   (f":{function_name}" if function_name else ""))


def _the_case_function(module: Any, text: str) -> Callable[..., Case]:
    own = [value for value in vars(module).values()
           if inspect.isfunction(value) and value.__module__ == module.__name__
           and not value.__name__.startswith("_")]
    declared = [f for f in own if isinstance(getattr(f, _SPEC_ATTRIBUTE, None), CaseSpec)]
    candidates = declared or [f for f in own if _returns_case(f)] or \
        [f for f in own if f.__name__ == CONVENTIONAL_NAME]
    if len(candidates) == 1:
        return candidates[0]
    if not candidates:
        raise ValueError(f"case file {text!r} defines no case function (a function marked "
                         f"with @declare_case, annotated '-> Case' or named "
                         f"{CONVENTIONAL_NAME!r})")
    names = ", ".join(f.__name__ for f in candidates)
    raise ValueError(f"case file {text!r} defines several case functions ({names}); pick one "
                     f"with {text}:NAME")


def _returns_case(function: Callable) -> bool:
    annotation = inspect.signature(function).return_annotation
    return annotation is Case or annotation in ("Case", "hybrid.simulation.case.Case") or \
        (isinstance(annotation, str) and annotation.endswith(".Case"))
