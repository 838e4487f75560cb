"""The API reference: Markdown pages generated from the public names' docstrings.

``python -m hybrid.apidoc docs/api`` writes one page per documented module and an index.
The modules are discovered, not listed: the package itself (what ``hybrid/__init__.py``
exports), every top-level module that declares ``__all__``, and every subpackage,
documented by its ``__all__`` when it has one, otherwise module by module (public modules,
numba ``*_kernels`` modules excepted, each by its ``__all__`` or the public classes and
functions it defines).

The build is strict so that a broken docstring fails the tests
(``tests/test_api_reference.py``): a public name without a docstring, or a docstring whose
cross-reference (``:class:`~hybrid.x.Y```, ``:func:``, ``:meth:``, ...) names nothing that
imports, is an error; all of them are collected and raised together as
:class:`ApiReferenceError`.
"""
from __future__ import annotations

import argparse
import importlib
import inspect
import pkgutil
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType
from typing import Any, Iterator

import hybrid

ROLE = re.compile(r":(?:class|func|meth|mod|data|attr|exc|obj):`~?([^`<>]+?)`")
"""A Sphinx-style cross-reference; group 1 is its (dotted) target."""


class ApiReferenceError(Exception):
    """The reference cannot be built: names without docstrings, references that do not
    resolve, modules that do not import. The message lists every problem."""

    def __init__(self, problems: list[str]) -> None:
        self.problems = list(problems)
        super().__init__(f"{len(problems)} problem(s) in the API reference:\n"
                         + "\n".join(f"  {problem}" for problem in problems))


@dataclass
class Page:
    """One module's page: its name, summary and the public objects documented on it."""

    module: str
    summary: str
    entries: list[tuple[str, Any]] = field(default_factory=list)

    @property
    def filename(self) -> str:
        return f"{self.module}.md"


def _is_public_module(name: str) -> bool:
    last = name.rsplit(".", 1)[-1]
    return not last.startswith("_") and not last.endswith("_kernels") and last != "__main__"


def _submodules(package: ModuleType) -> Iterator[str]:
    for info in pkgutil.iter_modules(package.__path__, package.__name__ + "."):
        if _is_public_module(info.name):
            yield info.name


def _documentable(obj: Any) -> bool:
    return inspect.isclass(obj) or inspect.isfunction(obj)


def _defined_names(module: ModuleType) -> list[str]:
    """``__all__``, or the public classes and functions the module defines itself."""
    declared = getattr(module, "__all__", None)
    if declared is not None:
        return [name for name in declared
                if not inspect.ismodule(getattr(module, name, None))]
    return sorted(name for name, obj in vars(module).items()
                  if not name.startswith("_") and _documentable(obj)
                  and getattr(obj, "__module__", None) == module.__name__)


def discover_pages() -> tuple[list[Page], list[str]]:
    """The pages of the reference and the problems met while importing."""
    problems: list[str] = []
    pages = [Page("hybrid", _summary(hybrid), [(name, getattr(hybrid, name))
                                               for name in hybrid.__all__
                                               if not name.startswith("__")])]
    for package_name in _submodules(hybrid):
        try:
            package = importlib.import_module(package_name)
        except Exception as error:  # a module that does not import is a broken reference
            problems.append(f"{package_name}: does not import ({type(error).__name__}: {error})")
            continue
        if not hasattr(package, "__path__") and getattr(package, "__all__", None) is None:
            continue  # a top-level module without __all__ (the command line) is no API
        modules = [package]
        if hasattr(package, "__path__") and getattr(package, "__all__", None) is None:
            modules = []
            for module_name in _submodules(package):
                try:
                    modules.append(importlib.import_module(module_name))
                except Exception as error:
                    problems.append(f"{module_name}: does not import "
                                    f"({type(error).__name__}: {error})")
        for module in modules:
            entries = []
            for name in _defined_names(module):
                if not hasattr(module, name):
                    problems.append(f"{module.__name__}.__all__ names {name!r}, which it lacks")
                    continue
                entries.append((name, getattr(module, name)))
            if entries:
                pages.append(Page(module.__name__, _summary(module), entries))
    return pages, problems


def _summary(obj: Any) -> str:
    doc = inspect.getdoc(obj) or ""
    return doc.split("\n\n", 1)[0].replace("\n", " ")


def _resolves(target: str, context: str) -> bool:
    """Whether a dotted reference names something importable: absolute, or relative to
    the class or module the docstring is in (as Sphinx resolves ``:meth:`run```), or a
    builtin name."""
    target = target.strip().rstrip("()")
    candidates = [target]
    if not target.startswith("hybrid"):
        parts = context.split(".")
        candidates += [".".join(parts[:i] + [target]) for i in range(len(parts), 0, -1)]
        candidates.append(f"builtins.{target}")
    for candidate in candidates:
        if _import_dotted(candidate) is not None:
            return True
    return False


def _import_dotted(path: str) -> Any:
    parts = path.split(".")
    for split in range(len(parts), 0, -1):
        try:
            obj: Any = importlib.import_module(".".join(parts[:split]))
        except Exception:
            continue
        try:
            for attribute in parts[split:]:
                obj = getattr(obj, attribute)
        except AttributeError:
            # a field or an instance attribute set in __init__ has no class attribute
            if inspect.isclass(obj) and attribute == parts[-1] and _instance_attribute(obj, attribute):
                return obj
            return None
        return obj
    return None


def _instance_attribute(cls: type, name: str) -> bool:
    if name in getattr(cls, "__dataclass_fields__", {}) or name in getattr(cls, "_fields", ()):
        return True
    for klass in cls.__mro__:
        if name in getattr(klass, "__annotations__", {}):
            return True
        init = vars(klass).get("__init__")
        if init is not None:
            try:
                if re.search(rf"self\.{re.escape(name)}\b\s*(:[^=]+)?=", inspect.getsource(init)):
                    return True
            except (OSError, TypeError):
                pass
    return False


def _members(cls: type) -> list[tuple[str, Any]]:
    """Public methods and properties a class defines or documents (not object's)."""
    members = []
    for name, value in vars(cls).items():
        if name.startswith("_") and name != "__call__":
            continue
        if isinstance(value, (staticmethod, classmethod)):
            value = value.__func__
        if inspect.isfunction(value) or isinstance(value, property):
            members.append((name, value))
    return members


class _Annotation:
    """An annotation kept as the source text (``from __future__ import annotations``)."""

    def __init__(self, text: str) -> None:
        self.text = text.strip("'\"")

    def __repr__(self) -> str:
        return self.text


def _signature(obj: Any) -> str:
    try:
        signature = inspect.signature(obj)
    except (TypeError, ValueError):
        return ""

    def plain(annotation: Any) -> Any:
        if annotation is inspect.Signature.empty:
            return annotation
        return _Annotation(annotation if isinstance(annotation, str)
                           else inspect.formatannotation(annotation))

    parameters = [parameter.replace(annotation=plain(parameter.annotation))
                  for parameter in signature.parameters.values()]
    returns = inspect.Signature.empty if inspect.isclass(obj) else \
        plain(signature.return_annotation)
    return str(signature.replace(parameters=parameters, return_annotation=returns))


def _check(page: Page, problems: list[str]) -> None:
    for name, obj in page.entries:
        qualified = f"{page.module}.{name}"
        if not _documentable(obj):
            continue
        if not inspect.getdoc(obj) or (inspect.isclass(obj) and obj.__doc__ is None):
            problems.append(f"{qualified}: no docstring")
        texts = [(qualified, inspect.getdoc(obj) or "")]
        if inspect.isclass(obj):
            texts += [(f"{qualified}.{member}", inspect.getdoc(value) or "")
                      for member, value in _members(obj)]
        module = getattr(obj, "__module__", page.module) or page.module
        context = f"{module}.{obj.__qualname__}" if inspect.isclass(obj) else module
        for where, text in texts:
            for target in ROLE.findall(text):
                if not _resolves(target, context):
                    problems.append(f"{where}: reference {target!r} does not resolve")


def _inline(text: str) -> str:
    """reST inline markup as Markdown: roles and double back-quotes as code."""
    text = ROLE.sub(lambda match: f"`{match.group(1).rsplit('.', 1)[-1]}`"
                    if "~" in match.group(0) else f"`{match.group(1)}`", text)
    return re.sub(r"``([^`]+)``", r"`\1`", text)


def _markdown(text: str) -> str:
    """reST-flavoured docstring text as Markdown: literal blocks fenced, roles as code,
    numpydoc section underlines (which Markdown reads as headings) as bold names."""
    lines = text.splitlines()
    prose: list[str] = []
    out: list[str] = []
    index = 0
    while index < len(lines):
        line = lines[index]
        if index + 1 < len(lines) and re.fullmatch(r"-{3,}", lines[index + 1].strip()) \
                and line.strip():
            prose += [f"**{line.strip()}**", ""]
            index += 2
            continue
        if line.rstrip().endswith("::"):
            stripped = line.rstrip()[:-2].rstrip()
            prose.append(stripped + (":" if stripped and not stripped.endswith(":") else ""))
            index += 1
            block: list[str] = []
            while index < len(lines) and (not lines[index].strip() or lines[index].startswith(" ")):
                block.append(lines[index])
                index += 1
            while block and not block[-1].strip():
                block.pop()
            while block and not block[0].strip():
                block.pop(0)
            indent = min((len(b) - len(b.lstrip()) for b in block if b.strip()), default=0)
            out += [_inline("\n".join(prose)), "", "```", *[b[indent:] for b in block], "```", ""]
            prose = []
            continue
        prose.append(line)
        index += 1
    out.append(_inline("\n".join(prose)))
    return "\n".join(out).strip("\n")


def render(page: Page) -> str:
    """One page as Markdown: each name's signature and docstring, a class's members."""
    lines = [f"# `{page.module}`", "", _markdown(page.summary), ""]
    for name, obj in page.entries:
        if inspect.isclass(obj):
            lines += [f"## class `{name}{_signature(obj)}`", "", _markdown(inspect.getdoc(obj) or ""), ""]
            for member, value in _members(obj):
                doc = inspect.getdoc(value)
                if isinstance(value, property):
                    lines += [f"### property `{name}.{member}`", ""]
                else:
                    lines += [f"### `{name}.{member}{_signature(value)}`", ""]
                if doc:
                    lines += [_markdown(doc), ""]
        elif inspect.isfunction(obj):
            lines += [f"## `{name}{_signature(obj)}`", "", _markdown(inspect.getdoc(obj) or ""), ""]
        else:
            lines += [f"## `{name}`", "", f"A constant: `{_short_repr(obj)}`.", ""]
    return "\n".join(lines).rstrip() + "\n"


def _short_repr(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def build(out_dir: str | Path | None = None) -> dict[str, str]:
    """Build the reference; returns ``{filename: markdown}`` and writes the files into
    ``out_dir`` when given. Raises :class:`ApiReferenceError` listing every problem."""
    pages, problems = discover_pages()
    for page in pages:
        _check(page, problems)
    if problems:
        raise ApiReferenceError(problems)
    files = {page.filename: render(page) for page in pages}
    index = ["# API reference", "", "Generated from the docstrings by "
             "`python -m hybrid.apidoc docs/api`.", ""]
    index += [f"- [`{page.module}`]({page.filename}): {_markdown(page.summary)}" for page in pages]
    files["index.md"] = "\n".join(index) + "\n"
    if out_dir is not None:
        directory = Path(out_dir)
        directory.mkdir(parents=True, exist_ok=True)
        for stale in directory.glob("*.md"):
            if stale.name not in files:
                stale.unlink()
        for name, text in files.items():
            (directory / name).write_text(text)
    return files


def main(argv: list[str] | None = None) -> int:
    """``python -m hybrid.apidoc [DIR]``: write the reference; exit 1 listing the problems."""
    parser = argparse.ArgumentParser(description="Write the API reference (Markdown) "
                                                 "generated from the docstrings.")
    parser.add_argument("out", type=Path, nargs="?", default=Path("docs/api"),
                        help="directory of the pages (default docs/api)")
    args = parser.parse_args(argv)
    try:
        files = build(args.out)
    except ApiReferenceError as error:
        print(error, file=sys.stderr)
        return 1
    print(f"wrote {len(files)} pages to {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
