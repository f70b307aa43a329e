"""3-tuple arithmetic for the state functions, and the AST rewriter that writes it out.

A robot's state function (``docs/kernels.md``) is written on 3-tuples (one entry per leg)
with the helpers below (``_add(a, b)``, ``_cross(a, b)``, ...) for readability.
:func:`expand_tuple_ops` rewrites every call of a helper into its entries in place (the
rules of :data:`TUPLE_OPS`, the same formulas and order of operations as the helpers) and
pastes the bodies of inlined functions at their calls, at import, so that numba sees one
body of plain scalar code (which vectorises). :func:`expand_tree` does the same on a
syntax tree (the driver generator's state loops, :mod:`.driver`).
"""

from __future__ import annotations

import ast
import inspect
import textwrap
from collections.abc import Callable
from typing import Any

from .numba_jit import jit

__all__ = [
    "TUPLE_OPS",
    "expand_tree",
    "expand_tuple_ops",
]

# ------------------------------------------------------------------ the rewriter


def _elem(node: ast.expr, k: int) -> ast.expr:
    """Entry k of a 3-tuple expression, expanding the tuple helpers (TUPLE_OPS)."""
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
        rule = TUPLE_OPS.get(node.func.id)
        if rule is not None and rule[0] == "tuple":
            return rule[1](node.args, k)
    if isinstance(node, ast.Tuple):
        return node.elts[k]
    if isinstance(node, ast.Name | ast.Subscript | ast.Attribute):
        return ast.Subscript(node, ast.Constant(k), ast.Load())
    raise ValueError(f"expand_tuple_ops: cannot take entry {k} of {ast.unparse(node)}")


def _bin(a: ast.expr, op: ast.operator, b: ast.expr) -> ast.expr:
    return ast.BinOp(a, op, b)


def _sum3(x: list[ast.expr]) -> ast.expr:
    return _bin(_bin(x[0], ast.Add(), x[1]), ast.Add(), x[2])


def _cross_k(a: ast.expr, b: ast.expr, k: int) -> ast.expr:
    i, j = (k + 1) % 3, (k + 2) % 3
    return _bin(
        _bin(_elem(a, i), ast.Mult(), _elem(b, j)),
        ast.Sub(),
        _bin(_elem(a, j), ast.Mult(), _elem(b, i)),
    )


def _matvec(m: ast.expr, y: ast.expr, idx: list[int]) -> ast.expr:
    return _sum3([_bin(_elem(m, i), ast.Mult(), _elem(y, j)) for j, i in enumerate(idx)])


#: The 3-tuple helpers that :func:`expand_tuple_ops` writes out entry by entry: name ->
#: ("tuple", entry k of the result) or ("scalar", the result). The same formulas (and
#: order of operations) as the helpers themselves (below).
TUPLE_OPS: dict[str, tuple[str, Callable[..., ast.expr]]] = {
    "_r": ("tuple", lambda a, k: _elem(a[0], (k + 1) % 3)),
    "_rb": ("tuple", lambda a, k: _elem(a[0], (k + 2) % 3)),
    "_add": ("tuple", lambda a, k: _bin(_elem(a[0], k), ast.Add(), _elem(a[1], k))),
    "_sub": ("tuple", lambda a, k: _bin(_elem(a[0], k), ast.Sub(), _elem(a[1], k))),
    "_mul": ("tuple", lambda a, k: _bin(_elem(a[0], k), ast.Mult(), _elem(a[1], k))),
    "_sm": ("tuple", lambda a, k: _bin(a[0], ast.Mult(), _elem(a[1], k))),
    "_cross": ("tuple", lambda a, k: _cross_k(a[0], a[1], k)),
    "_solve": ("tuple", lambda a, k: _matvec(a[0], a[1], [3 * k, 3 * k + 1, 3 * k + 2])),
    "_solve_t": ("tuple", lambda a, k: _matvec(a[0], a[1], [k, 3 + k, 6 + k])),
    "_t3": (
        "tuple",
        lambda a, k: ast.Subscript(a[0], _bin(a[1], ast.Add(), ast.Constant(k)), ast.Load()),
    ),
    "_pick": ("tuple", lambda a, k: ast.IfExp(a[0], _elem(a[1], k), _elem(a[2], k))),
    "_sum": ("scalar", lambda a: _sum3([_elem(a[0], k) for k in range(3)])),
    "_dot": (
        "scalar",
        lambda a: _sum3([_bin(_elem(a[0], k), ast.Mult(), _elem(a[1], k)) for k in range(3)]),
    ),
}


class _Expand(ast.NodeTransformer):
    def visit_Call(self, node: ast.Call) -> ast.AST:
        if isinstance(node.func, ast.Name) and node.func.id in TUPLE_OPS:
            kind, rule = TUPLE_OPS[node.func.id]
            if kind == "scalar":
                out = rule(node.args)
            else:
                out = ast.Tuple([_elem(node, k) for k in range(3)], ast.Load())
            return self.generic_visit(ast.copy_location(out, node))
        return self.generic_visit(node)


class _Rename(ast.NodeTransformer):
    def __init__(self, names: set[str], prefix: str) -> None:
        self.names, self.prefix = names, prefix

    def visit_Name(self, node: ast.Name) -> ast.Name:
        if node.id in self.names:
            return ast.copy_location(ast.Name(self.prefix + node.id, node.ctx), node)
        return node


class _InlineBodies(ast.NodeTransformer):
    """``targets = f(args)`` with f from ``bodies`` -> f's statements in place (locals
    prefixed, parameters bound to the arguments, the final ``return e`` -> ``targets =
    e``)."""

    def __init__(self, bodies: dict[str, ast.FunctionDef]) -> None:
        self.bodies = bodies
        self.count = 0

    def visit_Assign(self, node: ast.Assign) -> Any:
        call = node.value
        if not (
            isinstance(call, ast.Call)
            and isinstance(call.func, ast.Name)
            and call.func.id in self.bodies
        ):
            return node
        fdef = self.bodies[call.func.id]
        params = [a.arg for a in fdef.args.args]
        local = set(params) | {
            n.id
            for n in ast.walk(fdef)
            if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Store)
        }
        self.count += 1
        prefix = f"_{call.func.id.strip('_')}{self.count}_"
        body = [_Rename(local, prefix).visit(st) for st in _copy(fdef).body]
        if isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
            body = body[1:]  # the docstring
        ret = body[-1]
        if (
            not isinstance(ret, ast.Return)
            or ret.value is None
            or any(isinstance(n, ast.Return) for s in body[:-1] for n in ast.walk(s))
        ):
            raise ValueError(f"{call.func.id}: only a single final return can be inlined")
        binds = [
            ast.Assign([ast.Name(prefix + p, ast.Store())], a)
            for p, a in zip(params, call.args, strict=True)
        ]
        out = [*binds, *body[:-1], ast.Assign(node.targets, ret.value)]
        done: list[ast.stmt] = []
        for st in out:  # calls inside the pasted body, recursively
            new = self.visit(ast.copy_location(st, node))
            done.extend(new if isinstance(new, list) else [new])
        return done


def _copy(node: ast.FunctionDef) -> ast.FunctionDef:
    return ast.parse(ast.unparse(node)).body[0]  # type: ignore[return-value]


def _function_ast(fn: Callable[..., Any]) -> ast.Module:
    tree = ast.parse(textwrap.dedent(inspect.getsource(getattr(fn, "py_func", fn))))
    fdef = tree.body[0]
    if not isinstance(fdef, ast.FunctionDef):
        raise TypeError(f"expand_tuple_ops needs a function, got {fn!r}")
    fdef.decorator_list = []
    return tree


def expand_tree(
    tree: ast.Module,
    filename: str,
    firstlineno: int,
    namespace: dict[str, Any],
    inline: tuple = (),
) -> dict[str, Any]:
    """The functions of ``tree`` with the 3-tuple helpers written out and the bodies of
    ``inline`` pasted at their calls (:func:`expand_tuple_ops`), compiled as lines from
    ``firstlineno`` of ``filename`` (numba's cache is keyed by that file and line) with
    globals ``namespace``.

    Returns the names the tree defines.
    """
    if inline:
        bodies = {getattr(g, "py_func", g).__name__: _function_ast(g).body[0] for g in inline}
        tree = _InlineBodies(bodies).visit(tree)  # type: ignore[arg-type]
    tree = ast.fix_missing_locations(_Expand().visit(tree))
    ast.increment_lineno(tree, firstlineno - 1)
    ns: dict[str, Any] = {}
    exec(compile(tree, filename, "exec"), namespace, ns)
    return ns


def expand_tuple_ops(fn: Callable[..., Any] | None = None, *, inline: tuple = ()) -> Any:
    """``fn`` with every call of a 3-tuple helper (TUPLE_OPS) written out in place, and the
    bodies of the functions in ``inline`` (themselves expanded) pasted at their calls.

    The state bodies are written with helpers (``_add(a, b)``, ``_cross(a, b)``, ...) for
    readability. Left as calls, numba compiles each on its own (LLVM's SLP vectoriser then
    packs the three legs there, which keeps the sample loop from vectorising); inlined in
    numba's IR (``inline="always"``) each call site costs a copy of the callee's IR, tens
    of seconds for the state loop. Expanded in the source at import, the loop is plain
    scalar code with the same operations in the same order. The new function keeps the
    file and line numbers (numba's cache and tracebacks point at the source).
    """

    def deco(f: Callable[..., Any]) -> Callable[..., Any]:
        code, tree = f.__code__, _function_ast(f)
        ns = expand_tree(tree, code.co_filename, code.co_firstlineno, f.__globals__, inline)
        out = ns[f.__name__]
        out.__doc__ = f.__doc__
        return out

    return deco(fn) if fn is not None else deco


# ------------------------------------------------------------------ the helpers


@jit(inline=True)
def _t3(c, off):  # pragma: no cover - compiled
    return (c[off], c[off + 1], c[off + 2])


@jit(inline=True)
def _r(x):  # pragma: no cover - compiled
    """Roll to the second leg of each pair (numpy kernel: x[_J])."""
    return (x[1], x[2], x[0])


@jit(inline=True)
def _rb(x):  # pragma: no cover - compiled
    """Roll back (x[_JB])."""
    return (x[2], x[0], x[1])


@jit(inline=True)
def _add(a, b):  # pragma: no cover - compiled
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


@jit(inline=True)
def _sub(a, b):  # pragma: no cover - compiled
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@jit(inline=True)
def _mul(a, b):  # pragma: no cover - compiled
    return (a[0] * b[0], a[1] * b[1], a[2] * b[2])


@jit(inline=True)
def _sm(s, a):  # pragma: no cover - compiled
    return (s * a[0], s * a[1], s * a[2])


@jit(inline=True)
def _sum(a):  # pragma: no cover - compiled
    return a[0] + a[1] + a[2]


@jit(inline=True)
def _dot(a, b):  # pragma: no cover - compiled
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@jit(inline=True)
def _cross(a, b):  # pragma: no cover - compiled
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@jit(inline=True)
def _solve(m, y):  # pragma: no cover - compiled
    return (
        m[0] * y[0] + m[1] * y[1] + m[2] * y[2],
        m[3] * y[0] + m[4] * y[1] + m[5] * y[2],
        m[6] * y[0] + m[7] * y[1] + m[8] * y[2],
    )


@jit(inline=True)
def _solve_t(m, y):  # pragma: no cover - compiled
    return (
        m[0] * y[0] + m[3] * y[1] + m[6] * y[2],
        m[1] * y[0] + m[4] * y[1] + m[7] * y[2],
        m[2] * y[0] + m[5] * y[1] + m[8] * y[2],
    )


@jit(inline=True)
def _pick(flag, a, b):  # pragma: no cover - compiled
    """a if flag else b, entry by entry (selects, not a branch)."""
    return (a[0] if flag else b[0], a[1] if flag else b[1], a[2] if flag else b[2])
