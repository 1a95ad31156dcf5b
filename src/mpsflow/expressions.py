"""Case parameters and arithmetic expressions in case files.

A case may declare named numbers in a [parameters] table and use them in any
numeric value as a string that starts with '=':

    [parameters]
    water_level = 0.58
    [[fluid_block]]
    max = ["=2.39 - l0", "=2.44 - l0", "=l0 + water_level"]

`l0` is always defined (particles.spacing). `--set water_level=0.68` changes a
parameter. Expressions allow numbers, names, + - * / ** %, parentheses and the
functions min, max, floor, ceil, round, sqrt, abs.
"""
from __future__ import annotations

import ast
import math
import operator

def _power(a, b):
    # floats only (no huge integers) and a bounded exponent: "=9**9**9" must not hang
    if abs(b) > 64:
        raise ExpressionError(f"exponent {b!r} is too large (at most 64)")
    return float(a) ** float(b)


_BINARY = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul, ast.Div: operator.truediv,
           ast.Pow: _power, ast.Mod: operator.mod}
_UNARY = {ast.USub: operator.neg, ast.UAdd: operator.pos}
_FUNCS = {"min": min, "max": max, "floor": math.floor, "ceil": math.ceil, "round": round, "sqrt": math.sqrt,
          "abs": abs}


class ExpressionError(ValueError):
    pass


def evaluate(text: str, names: dict[str, float]) -> float:
    """Value of an arithmetic expression over `names` (no other Python)."""
    try:
        tree = ast.parse(text, mode="eval")
    except SyntaxError:
        raise ExpressionError(f"not an arithmetic expression: {text!r}") from None

    def ev(node):
        if isinstance(node, ast.Expression):
            return ev(node.body)
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) and not isinstance(node.value, bool):
            return node.value
        if isinstance(node, ast.Name):
            if node.id not in names:
                raise ExpressionError(f"unknown name {node.id!r} in {text!r} (known: {', '.join(sorted(names))})")
            return names[node.id]
        if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
            return _BINARY[type(node.op)](ev(node.left), ev(node.right))
        if isinstance(node, ast.UnaryOp) and type(node.op) in _UNARY:
            return _UNARY[type(node.op)](ev(node.operand))
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in _FUNCS and not node.keywords:
            return _FUNCS[node.func.id](*[ev(a) for a in node.args])
        raise ExpressionError(f"not allowed in an expression: {ast.unparse(node)!r} in {text!r}")

    try:
        value = ev(tree)
        if isinstance(value, complex) or not math.isfinite(value):
            raise ExpressionError(f"{text!r} has no finite real value")
        return float(value)
    except ExpressionError:
        raise
    except (ZeroDivisionError, OverflowError, ValueError, TypeError) as e:
        raise ExpressionError(f"cannot evaluate {text!r}: {e}") from None


def is_expression(v) -> bool:
    return isinstance(v, str) and v.startswith("=")


def substitute(data, names: dict[str, float], path: str = "", on_error=None):
    """A copy of `data` with every '=...' string replaced by its value."""
    if isinstance(data, dict):
        return {k: substitute(v, names, f"{path}.{k}" if path else k, on_error) for k, v in data.items()}
    if isinstance(data, list):
        return [substitute(v, names, f"{path}[{i}]", on_error) for i, v in enumerate(data)]
    if is_expression(data):
        try:
            return evaluate(data[1:], names)
        except ExpressionError as e:
            if on_error:
                on_error(path, str(e))
            raise
    return data
