"""Every exception tmo raises is a :class:`tmo.TmoError` (tmo/errors.py), checked by reading the source.

Each module under ``tmo/`` is parsed with :mod:`ast` and every ``raise`` statement is resolved against the
imported module:

- ``raise X(...)`` or ``raise X`` with ``X`` a class (a name, ``pkg.X``, or a name imported inside a
  function): ``X`` must be a :class:`tmo.TmoError` or a :class:`tmo.errors.Interrupted` (tmo's one
  ``KeyboardInterrupt``);
- ``raise f(...)`` with ``f`` a function that builds the error (``raise invalid(...)``): the return annotation
  of ``f`` must be such a class;
- a bare ``raise``, or ``raise e`` with ``e`` the name an ``except ... as e`` clause or a parameter bound
  (an exception caught elsewhere, re-raised as it is), passes;
- ``raise type(e)(...)`` re-raises a caught exception with more context and keeps its class, so it passes;
- a raise inside a ``try`` body whose ``except`` clause catches that class never leaves the function (a parse
  step signalling its own handler, which raises a tmo error), so it passes.

Anything else fails, unless :data:`ALLOWED` lists it with the reason.
"""

from __future__ import annotations

import ast
import builtins
import importlib
import typing
from pathlib import Path

import pytest

from tmo.errors import Interrupted, TmoError

ROOT = Path(__file__).resolve().parents[1]
MODULES = sorted(p.relative_to(ROOT) for p in (ROOT / "tmo").rglob("*.py"))

# The exceptions outside TmoError that tmo may raise: (where, the exception class's qualified name) -> why.
# ``where`` is "module path:function", with ``*`` for any module or function and "tmo/cli/*" for a folder.
ALLOWED: dict[tuple[str, str], str] = {
    ("*:__getattr__", "builtins.AttributeError"): (
        "a module's __getattr__ must raise AttributeError for an unknown name: hasattr(), getattr(m, x, d) "
        "and `from m import x` rely on it"
    ),
    ("tmo/cli/*:*", "click.exceptions.UsageError"): (
        "click's error for a bad combination of options: click prints the usage line and exits with status 2"
    ),
    (
        "tmo/cli/*:*",
        "click.exceptions.BadParameter",
    ): "click's error for one bad option value: it names the option and exits 2",
}


def _module_name(path: Path) -> str:
    parts = list(path.with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _is_tmo_error(obj: object) -> bool:
    return isinstance(obj, type) and issubclass(obj, (TmoError, Interrupted))


class _Scan(ast.NodeVisitor):
    """Collects ``(function, exception name, line)`` of every raise that is not a tmo error."""

    def __init__(self, module: object) -> None:
        self.module = module
        self.stack: list[str] = []  # enclosing function names
        self.bound: list[set[str]] = [set()]  # names bound by except clauses and parameters, per function
        self.local_imports: dict[str, tuple[str, str]] = {}
        self.caught: list[type] = []  # classes the enclosing try bodies of this function catch
        self.bad: list[tuple[str, str, int]] = []

    def visit_FunctionDef(self, node: ast.FunctionDef | ast.AsyncFunctionDef) -> None:
        a = node.args
        params = {x.arg for x in [*a.posonlyargs, *a.args, *a.kwonlyargs, a.vararg, a.kwarg] if x is not None}
        self.stack.append(node.name)
        self.bound.append(self.bound[-1] | params)
        outer, self.caught = self.caught, []  # a nested function's raises escape the outer try
        self.generic_visit(node)
        self.caught = outer
        self.bound.pop()
        self.stack.pop()

    def visit_AsyncFunctionDef(self, node: ast.AsyncFunctionDef) -> None:
        self.visit_FunctionDef(node)

    def visit_Try(self, node: ast.Try) -> None:
        caught: list[type] = []
        for handler in node.handlers:
            kinds = handler.type.elts if isinstance(handler.type, ast.Tuple) else [handler.type]
            for kind in kinds:
                obj = BaseException if kind is None else self._resolve(kind)
                if isinstance(obj, type):
                    caught.append(obj)
        self.caught += caught
        for stmt in node.body:
            self.visit(stmt)
        del self.caught[len(self.caught) - len(caught) :]
        for stmt in [*node.handlers, *node.orelse, *node.finalbody]:
            self.visit(stmt)

    def visit_ExceptHandler(self, node: ast.ExceptHandler) -> None:
        if node.name:
            self.bound[-1].add(node.name)
        self.generic_visit(node)

    def visit_ImportFrom(self, node: ast.ImportFrom) -> None:
        for alias in node.names:
            self.local_imports[alias.asname or alias.name] = (node.module or "", alias.name)

    def _lookup(self, name: str) -> object:
        ns = vars(self.module)
        if name in ns:
            return ns[name]
        if name in self.local_imports:
            mod, attr = self.local_imports[name]
            return getattr(importlib.import_module(mod), attr)
        return getattr(builtins, name, None)

    def _resolve(self, node: ast.expr) -> object:
        if isinstance(node, ast.Name):
            return self._lookup(node.id)
        if isinstance(node, ast.Attribute):
            base = self._resolve(node.value)
            return getattr(base, node.attr, None)
        return None

    def _passes(self, exc: ast.expr) -> bool:
        if isinstance(exc, ast.Name) and exc.id in self.bound[-1]:
            return True  # re-raise of a caught exception or of one passed in
        target = exc.func if isinstance(exc, ast.Call) else exc
        if isinstance(target, ast.Call) and isinstance(target.func, ast.Name) and target.func.id == "type":
            return True  # type(e)(...): the caught exception's own class
        obj = self._resolve(target)
        if isinstance(obj, type):
            # a tmo error, or a class the enclosing try of this function catches
            return _is_tmo_error(obj) or (bool(self.caught) and issubclass(obj, tuple(self.caught)))
        if isinstance(exc, ast.Call) and callable(obj):
            return _is_tmo_error(typing.get_type_hints(obj).get("return"))  # a function building the error
        return False

    def visit_Raise(self, node: ast.Raise) -> None:
        if node.exc is not None and not self._passes(node.exc):
            target = node.exc.func if isinstance(node.exc, ast.Call) else node.exc
            obj = self._resolve(target)
            name = f"{obj.__module__}.{obj.__qualname__}" if isinstance(obj, type) else ast.unparse(target)
            self.bad.append((self.stack[-1] if self.stack else "<module>", name, node.lineno))
        self.generic_visit(node)


def _allowed(path: Path, function: str, name: str) -> bool:
    for where, exc in ALLOWED:
        file, func = where.split(":")
        in_file = (
            file == "*"
            or file == path.as_posix()
            or (file.endswith("/*") and path.as_posix().startswith(file[:-1]))
        )
        if in_file and func in ("*", function) and exc == name:
            return True
    return False


def _scan(path: Path) -> list[tuple[str, str, int]]:
    tree = ast.parse((ROOT / path).read_text(encoding="utf-8"), filename=str(path))
    scan = _Scan(importlib.import_module(_module_name(path)))
    # a first pass for imports inside functions, which may come after the raise that uses them
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            scan.visit_ImportFrom(node)
    scan.visit(tree)
    return scan.bad


@pytest.mark.parametrize("path", MODULES, ids=str)
def test_every_raise_is_a_tmo_error(path: Path) -> None:
    bad = [
        f"{path}:{line} in {func}(): raise {name}"
        for func, name, line in _scan(path)
        if not _allowed(path, func, name)
    ]
    assert not bad, "raise a tmo.errors class (InputError, ConfigError, ...) instead:\n" + "\n".join(bad)


def test_the_scan_finds_raises_outside_tmo_errors() -> None:
    """The scan itself: a ValueError, a builtin re-raised by name, and a helper without a tmo return fail."""
    source = """
from tmo.errors import ConfigError, InputError


def helper() -> ValueError:
    return ValueError("x")


def good(e: Exception) -> None:
    try:
        raise InputError("x")
    except InputError as caught:
        raise caught from None
    raise ConfigError("x")


def bad() -> None:
    raise ValueError("x")


def bad_builtin() -> None:
    raise KeyError


def bad_helper() -> None:
    raise helper()


def caught_here(row: list[str]) -> None:
    try:
        if not row:
            raise ValueError("empty")
    except ValueError as e:
        raise InputError(str(e)) from None


def escapes_nested() -> None:
    try:
        def inner() -> None:
            raise KeyError("x")
    except KeyError:
        pass
    try:
        pass
    except ValueError:
        raise KeyError("from the handler") from None
"""
    module = type(importlib)("scan_probe")
    exec(compile(source, "scan_probe", "exec"), vars(module))
    scan = _Scan(module)
    scan.visit(ast.parse(source))
    assert [(f, n) for f, n, _ in scan.bad] == [
        ("bad", "builtins.ValueError"),
        ("bad_builtin", "builtins.KeyError"),
        ("bad_helper", "helper"),
        ("inner", "builtins.KeyError"),
        ("escapes_nested", "builtins.KeyError"),
    ]
