"""Build a :class:`HybridSystem` from SymPy expressions (exact Jacobians for free).

The vector field, guards, resets and failure conditions are SymPy expressions in the state
symbols, the parameter symbols and ``t``. They are printed (with common-subexpression
elimination) as Numba source for the engine; the Jacobian of the vector field is derived
symbolically, so equilibria and their eigenvalues are exact.

Example:
    >>> import sympy as sp
    >>> from qcmotion.core.system import Param
    >>> x, v, k = sp.symbols("x v k")
    >>> sys_ = symbolic_system("spring", states=[x, v], params=[(k, Param("k", 1.0, lo=0))],
    ...                        rhs=[v, -k * x])
    >>> sys_.has_jacobian
    True
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import sympy as sp
from sympy.printing.pycode import PythonCodePrinter

from qcmotion.core.system import Guard, HybridSystem, Param

__all__ = ["SymGuard", "symbolic_system", "NumbaPrinter", "print_block",
           "event_derivative_source"]

T = sp.Symbol("t")


class NumbaPrinter(PythonCodePrinter):
    """Python printer with symbols renamed (``y[i]``, ``p[j]``) and Numba-friendly forms."""

    def __init__(self, names: dict[sp.Symbol, str]):
        super().__init__({"fully_qualified_modules": True, "standard": "python3"})
        self._names = names

    def _print_Symbol(self, expr):  # noqa: N802 (SymPy naming)
        if expr in self._names:
            return self._names[expr]
        return super()._print_Symbol(expr)

    def _print_Heaviside(self, expr):  # noqa: N802
        arg = self._print(expr.args[0])
        return f"(1.0 if ({arg}) > 0.0 else 0.0)"

    def _print_Max(self, expr):  # noqa: N802
        args = [self._print(a) for a in expr.args]
        out = args[0]
        for a in args[1:]:
            out = f"max({out}, {a})"
        return out

    def _print_Min(self, expr):  # noqa: N802
        args = [self._print(a) for a in expr.args]
        out = args[0]
        for a in args[1:]:
            out = f"min({out}, {a})"
        return out

    def _print_Pow(self, expr, rational=False):  # noqa: N802
        """Integer powers as products (``x**2.0`` would call ``pow``), ``x**-n`` as
        ``1.0 / (...)``, ``x**0.5`` as ``math.sqrt``."""
        b, e = expr.args
        if e.is_Integer and 1 <= abs(int(e)) <= 4:
            base = self.parenthesize(b, 100)
            prod = "(" + "*".join([base] * abs(int(e))) + ")"
            return prod if int(e) > 0 else f"(1.0 / {prod})"
        if e == sp.Rational(1, 2):
            return f"math.sqrt({self._print(b)})"
        return super()._print_Pow(expr, rational=rational)

    def _print_Integer(self, expr):  # noqa: N802 - floats everywhere physics happens
        return f"{float(expr.p)!r}"

    def _print_Rational(self, expr):  # noqa: N802
        return f"({float(expr.p)!r} / {float(expr.q)!r})"


def print_block(exprs: Sequence[sp.Expr], targets: Sequence[str], printer: NumbaPrinter,
                indent: str = "    ") -> str:
    """Assignments ``target = expr`` with common subexpressions hoisted into locals."""
    replacements, reduced = sp.cse(list(exprs), symbols=sp.numbered_symbols("_c"))
    lines = []
    for sym, val in replacements:
        lines.append(f"{indent}{sym} = {printer.doprint(val)}")
    for tgt, ex in zip(targets, reduced, strict=True):
        lines.append(f"{indent}{tgt} = {printer.doprint(ex)}")
    return "\n".join(lines) if lines else f"{indent}pass"


@dataclass(frozen=True)
class SymGuard:
    """A guard for :func:`symbolic_system`.

    Arguments:
        name: guard name.
        expr: guard function g(t, y, p); events fire at its zero crossings.
        direction: +1 rising, -1 falling, 0 either.
        reset: post-event state, one expression per state (None: identity).
        accept: condition; when it is false at the crossing the event is ignored.
        failures: ``(code, condition)`` pairs checked at the event before the reset.
    """

    name: str
    expr: sp.Expr
    direction: int = 0
    reset: Sequence[sp.Expr] | None = None
    accept: Any = None
    failures: Sequence[tuple[int, Any]] = field(default_factory=tuple)


def kink_functions(exprs: Sequence[sp.Expr]) -> list[sp.Expr]:
    """Functions whose zeros are the corners of ``exprs``: ``a - b`` of every ``Max(a, b)``
    / ``Min(a, b)`` and the argument of every ``Abs`` / ``Heaviside`` (deduplicated up to
    sign)."""
    out: list[sp.Expr] = []
    for e in exprs:
        for node in sp.preorder_traversal(e):
            if isinstance(node, (sp.Max, sp.Min)) and len(node.args) == 2:
                f = node.args[0] - node.args[1]
            elif isinstance(node, (sp.Abs, sp.Heaviside)):
                f = node.args[0]
            else:
                continue
            if not f.free_symbols:
                continue
            if not any(sp.simplify(f - g) == 0 or sp.simplify(f + g) == 0 for g in out):
                out.append(f)
    return out


def _smooth_part(expr: sp.Expr) -> sp.Expr:
    """``expr`` with ``DiracDelta`` terms dropped: derivatives are taken away from the
    corners of ``Max``/``Heaviside`` (the engine ends steps exactly at them, see kinks)."""
    return expr.replace(sp.DiracDelta, lambda *args: sp.Integer(0))


def event_derivative_source(states: Sequence[sp.Symbol], guards: Sequence[SymGuard],
                            pr: NumbaPrinter) -> list[str]:
    """Source of the event derivatives the exact step-map Jacobian needs
    (:mod:`qcmotion.core.variational`).

    ``jac_guard(k, t, y, p, G) -> float`` writes the gradient of guard ``k`` with respect
    to the state into ``G`` and returns its partial time derivative; ``jac_reset(k, t, y,
    p, R, Rt)`` writes the Jacobian of guard ``k``'s reset map into ``R`` (``n x n``) and
    its partial time derivative into ``Rt``. Both write every entry.

    Arguments:
        states: state symbols in order.
        guards: the guards (kinks included: identity resets).
        pr: the printer of the model.

    Returns:
        Source lines.
    """
    n = len(states)
    ys = sp.Matrix(states)
    out = ["@njit", "def jac_guard(k, t, y, p, G):"]
    for k, g in enumerate(guards):
        grad = [_smooth_part(sp.diff(g.expr, s)) for s in states]
        gt = _smooth_part(sp.diff(g.expr, T))
        out += [f"    if k == {k}:",
                print_block([*grad, gt], [*(f"G[{i}]" for i in range(n)), "gt"], pr,
                            "        "),
                "        return gt"]
    out += ["    return 0.0", "", "@njit", "def jac_reset(k, t, y, p, R, Rt):"]
    for k, g in enumerate(guards):
        exprs = sp.Matrix(list(g.reset) if g.reset is not None else list(states))
        DR = exprs.jacobian(ys)
        flat = [_smooth_part(DR[i, j]) for i in range(n) for j in range(n)]
        flat += [_smooth_part(sp.diff(e, T)) for e in exprs]
        targets = [f"R[{i}, {j}]" for i in range(n) for j in range(n)]
        targets += [f"Rt[{i}]" for i in range(n)]
        out += [f"    if k == {k}:", print_block(flat, targets, pr, "        "),
                "        return"]
    out += ["    return", ""]
    return out


def _reset_source(states: Sequence[sp.Symbol], guards: Sequence[SymGuard],
                  pr: NumbaPrinter) -> list[str]:
    """Source lines of ``reset``: per guard its acceptance test, failure codes and map."""
    n = len(states)
    src = ["@njit", "def reset(k, t, y, p, y_new):"]
    for k, g in enumerate(guards):
        src.append(f"    if k == {k}:")
        if g.accept is not None:
            src.append(f"        if not ({pr.doprint(g.accept)}):")
            src.append("            return -1")
        for code, cond in g.failures:
            src.append(f"        if {pr.doprint(cond)}:")
            src.append(f"            return {int(code)}")
        exprs = list(g.reset) if g.reset is not None else list(states)
        src.append(print_block(exprs, [f"y_new[{i}]" for i in range(n)], pr, "        "))
        src.append("        return 0")
    return src + ["    return -1", ""]


def _check_source(checks: Sequence[tuple[int, Any]], pr: NumbaPrinter) -> list[str]:
    """Source lines of ``check``: the first failure condition that holds, else 0."""
    src = ["@njit", "def check(t, y, p):"]
    for code, cond in checks:
        src.append(f"    if {pr.doprint(cond)}:")
        src.append(f"        return {int(code)}")
    return src + ["    return 0", ""]


def _jacobian_source(jac_exprs: sp.Matrix, pr: NumbaPrinter) -> list[str]:
    """Source lines of ``jac``: the nonzero entries of the field's Jacobian (smooth parts)."""
    n = jac_exprs.shape[0]
    flat, targets = [], []
    for i in range(n):
        for j in range(jac_exprs.shape[1]):
            if jac_exprs[i, j] != 0:
                flat.append(_smooth_part(jac_exprs[i, j]))
                targets.append(f"J[{i}, {j}]")
    return ["@njit", "def jac(t, y, p, J):", print_block(flat, targets, pr), ""]


def symbolic_system(name: str, states: Sequence[sp.Symbol],
                    params: Sequence[tuple[sp.Symbol, Param]], rhs: Sequence[sp.Expr],
                    guards: Sequence[SymGuard] = (),
                    checks: Sequence[tuple[int, Any]] = (),
                    jacobian: bool = True, kinks: bool = True,
                    **kwargs: Any) -> HybridSystem:
    """Generate a :class:`HybridSystem` from SymPy expressions.

    Arguments:
        name: model name.
        states: state symbols in order (their names become the state names).
        params: ``(symbol, Param)`` pairs in order.
        rhs: time derivative of each state.
        guards: :class:`SymGuard` list.
        checks: ``(code, condition)``: the state is a failure ``code`` when condition holds.
        jacobian: derive the exact Jacobian of ``rhs`` and the guard and reset derivatives
            of :func:`event_derivative_source` (exact step-map Jacobians).
        kinks: end integration steps exactly at the corners of ``rhs`` (zeros of
            :func:`kink_functions`), appended as kink guards (see
            :class:`~qcmotion.core.system.HybridSystem`).
        kwargs: passed to :class:`HybridSystem` (x0, section, description, ...).

    Returns:
        The system; its ``meta['sympy']`` holds the expressions.
    """
    states = list(states)
    if len(rhs) != len(states):
        raise ValueError(f"{name}: {len(rhs)} rhs expressions for {len(states)} states")
    names: dict[sp.Symbol, str] = {T: "t"}
    for i, s in enumerate(states):
        names[s] = f"y[{i}]"
    for j, (s, _) in enumerate(params):
        names[s] = f"p[{j}]"
    pr = NumbaPrinter(names)
    n = len(states)
    n_kinks = 0
    if kinks:
        corners = kink_functions(rhs)
        guards = [*guards, *(SymGuard(f"kink:{f}", f, direction=0) for f in corners)]
        n_kinks = len(corners)
    src = ["@njit", "def rhs(t, y, p, dy):",
           print_block(rhs, [f"dy[{i}]" for i in range(n)], pr), ""]
    src += ["@njit", "def guard(t, y, p, g):",
            print_block([g.expr for g in guards], [f"g[{k}]" for k in range(len(guards))], pr),
            ""]
    src += _reset_source(states, guards, pr)
    src += _check_source(checks, pr)
    jac_exprs = None
    if jacobian:
        jac_exprs = sp.Matrix(rhs).jacobian(sp.Matrix(states))
        src += _jacobian_source(jac_exprs, pr)
        src += event_derivative_source(states, guards, pr)
    meta = dict(kwargs.pop("meta", {}) or {})
    meta["sympy"] = {"states": states, "params": [s for s, _ in params], "rhs": list(rhs),
                     "jacobian": jac_exprs}
    return HybridSystem(
        name=name,
        states=tuple(str(s) for s in states),
        params=tuple(pm for _, pm in params),
        source="\n".join(src),
        guards=tuple(Guard(g.name, g.direction) for g in guards),
        has_jacobian=jacobian,
        has_step_jacobian=jacobian,
        kinks=n_kinks,
        meta=meta,
        **kwargs,
    )
