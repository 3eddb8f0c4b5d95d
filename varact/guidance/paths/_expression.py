"""Safe parsing of numpy expressions of one variable, e.g. ``"5 + 14*cos(t)"``.

Only arithmetic, numeric constants, the variable, ``pi``/``e`` and a fixed list of numpy
functions are allowed, so an expression read from a scenario file cannot run arbitrary code.
"""

from __future__ import annotations

import ast
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from varact.errors import ValidationError

__all__ = ["compile_expression"]

_FUNCTIONS: dict[str, Callable[..., NDArray[np.float64]]] = {
    name: getattr(np, name)
    for name in (
        "sin", "cos", "tan", "arcsin", "arccos", "arctan", "arctan2", "sinh", "cosh", "tanh",
        "exp", "log", "log10", "sqrt", "abs", "sign", "hypot", "minimum", "maximum",
    )
}
_CONSTANTS = {"pi": np.pi, "e": np.e}
_ALLOWED = (
    ast.Expression, ast.BinOp, ast.UnaryOp, ast.Call, ast.Name, ast.Load, ast.Constant,
    ast.Add, ast.Sub, ast.Mult, ast.Div, ast.Pow, ast.USub, ast.UAdd, ast.Mod,
)


def compile_expression(
    name: str, text: str, variable: str = "t"
) -> Callable[[NDArray[np.float64]], NDArray[np.float64]]:
    """Return a vectorised function of ``variable`` computing the expression ``text``.

    Raises
    ------
    ValidationError
        If the text does not parse or uses anything outside the allowed subset.
    """
    try:
        tree = ast.parse(text, mode="eval")
    except SyntaxError as error:
        raise ValidationError(name, "a valid numpy expression", text, str(error)) from None
    for node in ast.walk(tree):
        if not isinstance(node, _ALLOWED):
            raise ValidationError(name, "arithmetic on t with numpy functions only", text,
                                  f"{type(node).__name__} is not allowed")
        if isinstance(node, ast.Name) and node.id not in _FUNCTIONS and node.id not in _CONSTANTS \
                and node.id != variable:
            raise ValidationError(name, f"an expression of {variable!r}", text,
                                  f"unknown name {node.id!r}; allowed functions: "
                                  + ", ".join(sorted(_FUNCTIONS)))
        if isinstance(node, ast.Call) and not (isinstance(node.func, ast.Name)
                                               and node.func.id in _FUNCTIONS):
            raise ValidationError(name, "calls to numpy functions only", text)
        if isinstance(node, ast.Constant) and not isinstance(node.value, (int, float)):
            raise ValidationError(name, "numeric constants only", text)
    code = compile(tree, f"<{name}>", "eval")
    namespace = {"__builtins__": {}, **_FUNCTIONS, **_CONSTANTS}

    def function(t: NDArray[np.float64]) -> NDArray[np.float64]:
        value = eval(code, namespace, {variable: t})  # noqa: S307 - the AST is whitelisted
        return np.broadcast_to(np.asarray(value, dtype=float), np.shape(t))

    function.__doc__ = f"{variable} -> {text}"
    return function
