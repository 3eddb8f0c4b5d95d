"""Safe parsing of numpy expressions of one variable, e.g. ``"5 + 14*cos(t)"``.

Only arithmetic, numeric constants, the variable, ``pi``/``e`` and a fixed list of numpy
functions are allowed, so an expression read from a scenario file cannot run arbitrary code.
An expression comes from an untrusted file, so its evaluation is bounded before anything
runs: its length (:data:`MAX_LENGTH` characters), its nesting depth (:data:`MAX_DEPTH`), the
size of its constants (:data:`MAX_CONSTANT`) and of every exponent that does not depend on the
variable (:data:`MAX_EXPONENT`). Numbers are evaluated as floats (integer literals are
converted), so no operation can build an arbitrarily large Python integer; a float that
overflows becomes ``inf``, which the callers refuse as a non-finite value.
"""

from __future__ import annotations

import ast
import math
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from varact.errors import Described, ValidationError

__all__ = ["MAX_CONSTANT", "MAX_DEPTH", "MAX_EXPONENT", "MAX_LENGTH", "CompiledExpression",
           "compile_expression"]

#: longest accepted expression [characters]
MAX_LENGTH = 1000
#: deepest accepted nesting of operations and calls (levels of the syntax tree)
MAX_DEPTH = 32
#: largest accepted magnitude of a numeric constant
MAX_CONSTANT = 1e12
#: largest accepted magnitude of an exponent that does not depend on the variable
MAX_EXPONENT = 100.0

_FUNCTIONS: dict[str, Callable[..., NDArray[np.float64]]] = {
    name: getattr(np, name)
    for name in (
        "sin", "cos", "tan", "arcsin", "arccos", "arctan", "arctan2", "sinh", "cosh", "tanh",
        "exp", "log", "log10", "sqrt", "abs", "sign", "hypot", "minimum", "maximum",
    )
}
_CONSTANTS = {"pi": np.pi, "e": np.e}
#: the only names an expression's code can reach (no builtins)
_NAMESPACE = {"__builtins__": {}, **_FUNCTIONS, **_CONSTANTS}
_ALLOWED = (
    ast.Expression, ast.BinOp, ast.UnaryOp, ast.Call, ast.Name, ast.Load, ast.Constant,
    ast.Add, ast.Sub, ast.Mult, ast.Div, ast.Pow, ast.USub, ast.UAdd, ast.Mod,
)
_BINARY = {ast.Add: np.add, ast.Sub: np.subtract, ast.Mult: np.multiply,
           ast.Div: np.divide, ast.Pow: np.power, ast.Mod: np.mod}


def _depth(tree: ast.AST) -> int:
    """Depth of the syntax tree, computed without recursion."""
    deepest = 0
    stack = [(tree, 1)]
    while stack:
        node, level = stack.pop()
        deepest = max(deepest, level)
        if level > MAX_DEPTH:
            break
        stack.extend((child, level + 1) for child in ast.iter_child_nodes(node))
    return deepest


def _uses(node: ast.AST, variable: str) -> bool:
    return any(isinstance(n, ast.Name) and n.id == variable for n in ast.walk(node))


def _constant_value(node: ast.AST) -> float:
    """Evaluate a sub-tree without the variable, in float64 (overflow gives inf or NaN)."""
    with np.errstate(all="ignore"):
        if isinstance(node, ast.Constant):
            return float(node.value)
        if isinstance(node, ast.Name):
            return float(_CONSTANTS[node.id])
        if isinstance(node, ast.UnaryOp):
            value = _constant_value(node.operand)
            return -value if isinstance(node.op, ast.USub) else value
        if isinstance(node, ast.BinOp):
            left, right = _constant_value(node.left), _constant_value(node.right)
            if isinstance(node.op, ast.Pow) and abs(right) > MAX_EXPONENT:
                return math.inf
            return float(_BINARY[type(node.op)](np.float64(left), np.float64(right)))
        assert isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
        arguments = [np.float64(_constant_value(a)) for a in node.args]
        return float(_FUNCTIONS[node.func.id](*arguments))


class _FloatConstants(ast.NodeTransformer):
    """Turn integer literals into floats, so ``**`` never builds a huge Python integer."""

    def visit_Constant(self, node: ast.Constant) -> ast.Constant:
        return ast.copy_location(ast.Constant(float(node.value)), node)


def compile_expression(
    name: str, text: str, variable: str | tuple[str, ...] = "t"
) -> CompiledExpression:
    """Return a vectorised function of ``variable`` computing the expression ``text``.

    ``variable`` may be a tuple of names (e.g. ``("t", "x", "y")``): the function then takes
    one argument per name, in that order.

    Raises
    ------
    ValidationError
        If the text is too long or too deeply nested, does not parse, uses anything outside
        the allowed subset, or holds a constant or a constant exponent beyond the limits
        (:data:`MAX_LENGTH`, :data:`MAX_DEPTH`, :data:`MAX_CONSTANT`, :data:`MAX_EXPONENT`).
    """
    if not isinstance(text, str):
        raise ValidationError(name, "a numpy expression string", text)
    if len(text) > MAX_LENGTH:
        raise ValidationError(name, f"an expression of at most {MAX_LENGTH} characters",
                              Described(f"{len(text)} characters"))
    try:
        tree = ast.parse(text, mode="eval")
    except SyntaxError as error:
        raise ValidationError(name, "a valid numpy expression", text, str(error)) from None
    except (RecursionError, MemoryError):
        raise ValidationError(name, f"an expression nested at most {MAX_DEPTH} levels deep",
                              text, "It is too deeply nested to parse.") from None
    variables = (variable,) if isinstance(variable, str) else tuple(variable)
    if _depth(tree) > MAX_DEPTH:
        raise ValidationError(name, f"an expression nested at most {MAX_DEPTH} levels deep",
                              text, "Simplify it (e.g. repeated signs or parentheses).")
    for node in ast.walk(tree):
        if not isinstance(node, _ALLOWED):
            raise ValidationError(name, "arithmetic on t with numpy functions only", text,
                                  f"{type(node).__name__} is not allowed")
        if isinstance(node, ast.Name) and node.id not in _FUNCTIONS and node.id not in _CONSTANTS \
                and node.id not in variables:
            raise ValidationError(name, f"an expression of {', '.join(map(repr, variables))}",
                                  text,
                                  f"unknown name {node.id!r}; allowed functions: "
                                  + ", ".join(sorted(_FUNCTIONS)))
        if isinstance(node, ast.Call) and not (isinstance(node.func, ast.Name)
                                               and node.func.id in _FUNCTIONS
                                               and not node.keywords):
            raise ValidationError(name, "calls to numpy functions only", text)
        if isinstance(node, ast.Constant):
            if isinstance(node.value, bool) or not isinstance(node.value, (int, float)):
                raise ValidationError(name, "numeric constants only", text)
            if not abs(node.value) <= MAX_CONSTANT:  # also refuses nan; ints compare exactly
                raise ValidationError(name, f"constants of magnitude <= {MAX_CONSTANT:g}", text,
                                      f"{node.value!r:.40} is too large.")
    for node in ast.walk(tree):
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Pow) \
                and not any(_uses(node.right, v) for v in variables):
            exponent = _constant_value(node.right)
            if not abs(exponent) <= MAX_EXPONENT:
                raise ValidationError(name, f"exponents of magnitude <= {MAX_EXPONENT:g}", text,
                                      f"The exponent {ast.unparse(node.right)} evaluates to "
                                      f"{exponent:g}")
    tree = ast.fix_missing_locations(_FloatConstants().visit(tree))
    code = compile(tree, f"<{name}>", "eval")
    return CompiledExpression(name, text, variables, code)


class CompiledExpression:
    """A checked expression, callable on arrays; it pickles as its text (recompiled on load).

    Built by :func:`compile_expression`. Called with one array per variable, it returns the
    expression's value broadcast to their common shape, as floats.
    """

    __slots__ = ("_code", "name", "text", "variables")

    def __init__(self, name: str, text: str, variables: tuple[str, ...], code: Any) -> None:
        self.name, self.text, self.variables, self._code = name, text, variables, code

    def __call__(self, *values: NDArray[np.float64]) -> NDArray[np.float64]:
        """The expression at ``values`` (one per variable, in order)."""
        if len(values) != len(self.variables):
            raise TypeError(f"{self.name} takes {len(self.variables)} argument(s) "
                            f"({', '.join(self.variables)}), got {len(values)}")
        value = eval(self._code, _NAMESPACE,  # noqa: S307 - the AST is whitelisted
                     dict(zip(self.variables, values, strict=True)))
        shape = np.shape(values[0]) if len(values) == 1 else np.broadcast(*values).shape
        return np.broadcast_to(np.asarray(value, dtype=float), shape)

    def __reduce__(self) -> tuple[Any, tuple[str, str, tuple[str, ...]]]:
        """Pickle as ``compile_expression(name, text, variables)`` (code objects do not pickle)."""
        return compile_expression, (self.name, self.text, self.variables)

    def __repr__(self) -> str:
        return f"CompiledExpression({self.name!r}: {', '.join(self.variables)} -> {self.text!r})"
